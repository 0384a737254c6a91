import os
import sys
from pathlib import Path

import numpy as np
import pytest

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


def _world_model(details: bool):
    import hdloc
    from sim_worlds import TourGenerator, TourSpec

    g = TourGenerator(TourSpec(route="partial", frames=120, width=WORLD_W, height=WORLD_H, details=details))
    frames = [g.render(i, False)[0] for i in range(120)]
    cfg = hdloc.LocationConfig(percepts=hdloc.PerceptConfig(k=16, min_cluster_size=0.005))
    return hdloc.train_location_model(frames, cfg), frames


@pytest.fixture(scope="session")
def world_model():
    """A model trained on the first 120 frames of the partial route (H1, the start of H2) of the
    default world (with its fittings), and those frames. Shared by the test modules: copy the model
    before teaching it anything."""
    return _world_model(True)


@pytest.fixture(scope="session")
def plain_world_model():
    """:func:`world_model` on the plain world (``details=False``: painted walls, tiles, lamps), the
    building the thesis describes, for the thesis's detectors where their premise holds."""
    return _world_model(False)
