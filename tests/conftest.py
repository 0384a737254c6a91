import contextlib
import os
import sys
from pathlib import Path

import numpy as np
import pytest

try:
    import fcntl
except ImportError:  # no file locks: each worker renders for itself (the files are written atomically)
    fcntl = None

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture
def rng():
    """One seeded generator per test (never global state)."""
    return np.random.default_rng(12345)


def blocky_frame(rng, h=120, w=160, n_colours=6, block=20):
    """A frame of flat colour blocks plus a little noise: few bins per patch, like a corridor."""
    palette = rng.integers(0, 256, size=(n_colours, 3))
    gh, gw = -(-h // block), -(-w // block)
    idx = rng.integers(0, n_colours, size=(gh, gw))
    img = palette[idx].repeat(block, 0).repeat(block, 1)[:h, :w]
    img = img + rng.integers(-6, 7, size=img.shape)
    return np.ascontiguousarray(np.clip(img, 0, 255).astype(np.uint8))


@pytest.fixture
def frame(rng):
    return blocky_frame(rng)


#: frame size of the rendered-world novelty tests
WORLD_W, WORLD_H = 240, 160


@pytest.fixture(scope="session")
def shared(tmp_path_factory) -> Path:
    """A folder the whole test run shares — every xdist worker — made anew for each run (so nothing
    in it outlives the code that wrote it)."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared"
    root.mkdir(exist_ok=True)
    return root


@contextlib.contextmanager
def _only_one(lock: Path):
    """One worker at a time in the block (the others wait, then find its files)."""
    with open(lock, "a") as fh:
        if fcntl is not None:
            fcntl.flock(fh, fcntl.LOCK_EX)
        yield


def cached_frames(shared: Path, spec) -> list:
    """The RGB frames of ``spec``'s tour, rendered once for the whole test run (keyed by the
    ``TourSpec``'s hash) and read back by every later caller, in any worker."""
    import hashlib
    import json

    from sim_worlds import TourGenerator

    key = hashlib.sha256(json.dumps(spec.to_json(), sort_keys=True, default=str).encode()).hexdigest()[:16]
    path = shared / f"tour-{key}.npy"
    with _only_one(shared / f"tour-{key}.lock"):
        if not path.exists():
            g = TourGenerator(spec)
            tmp = shared / f".tmp-{key}-{os.getpid()}.npy"
            np.save(tmp, np.stack([g.render(i, False)[0] for i in range(len(g))]))
            os.replace(tmp, path)
    return list(np.load(path))


@pytest.fixture(scope="session")
def tour_frames(shared):
    """``tour_frames(spec)``: :func:`cached_frames` of a ``TourSpec`` (frames only, no truth)."""
    return lambda spec: cached_frames(shared, spec)


def _world_model(details: bool, shared: Path):
    """The model of :func:`world_model`, trained once for the whole test run and loaded by the
    other workers (a saved model answers as the trained one: tests/library/test_model.py)."""
    import hdloc
    from sim_worlds import TourSpec

    frames = cached_frames(
        shared, TourSpec(route="partial", frames=120, width=WORLD_W, height=WORLD_H, details=details)
    )
    path = shared / f"world_model-{details}.npz"
    with _only_one(shared / f"world_model-{details}.lock"):
        if not path.exists():
            cfg = hdloc.LocationConfig(percepts=hdloc.PerceptConfig(k=16, min_cluster_size=0.005))
            hdloc.train_location_model(frames, cfg).save(path)  # written under a temporary name, renamed
    return hdloc.load_model(path), frames


@pytest.fixture(scope="session")
def world_model(shared):
    """A model trained on the first 120 frames of the partial route (H1, the start of H2) of the
    default world (with its fittings), and those frames. Shared by the test modules: copy the model
    before teaching it anything."""
    return _world_model(True, shared)


@pytest.fixture(scope="session")
def plain_world_model(shared):
    """:func:`world_model` on the plain world (``details=False``: painted walls, tiles, lamps), the
    building the thesis describes, for the thesis's detectors where their premise holds."""
    return _world_model(False, shared)
