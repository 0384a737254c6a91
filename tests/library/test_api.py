"""The public API: the workflow at the top, each stage's names in its subpackage, nothing private in the README."""

import importlib
import re
from pathlib import Path

import numpy as np
import pytest

import hdloc

SUBPACKAGES = (
    "features",
    "percepts",
    "regions",
    "recognition",
    "memory",
    "novelty",
    "reflections",
    "comparison",
    "evaluation",
)


def test_the_top_level_names_the_workflow():
    assert 20 <= len(hdloc.__all__) <= 30
    for name in hdloc.__all__:
        assert getattr(hdloc, name) is not None
    # the returned types of the workflow functions are exported with them
    for name in ("LocationModel", "Recognition", "PlaceMatch", "NoveltyStep", "PatchFeatures"):
        assert name in hdloc.__all__


def test_each_stage_is_public_in_its_subpackage():
    for sub in SUBPACKAGES:
        mod = importlib.import_module(f"hdloc.{sub}")
        assert mod.__doc__ and mod.__all__, sub
        for name in mod.__all__:
            assert getattr(mod, name) is not None, f"hdloc.{sub}.{name}"
    # the top-level names of earlier releases fail, naming their subpackage, which has them
    for name, home in hdloc._MOVED.items():
        mod = importlib.import_module(f"hdloc.{home}")
        assert name in mod.__all__, name
        with pytest.raises(AttributeError, match=rf"hdloc\.{name} is hdloc\.{home}\.{name}"):
            getattr(hdloc, name)


def test_the_readme_touches_no_private_name():
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    code = "\n".join(re.findall(r"```python\n(.*?)```", text, re.S))
    assert code
    assert not re.findall(r"\bhdloc(?:\.\w+)*\._\w+", code)
    assert "SEARCH_THREADS" not in code


def test_the_package_list_ships_every_subpackage():
    """A wheel (``pip install .``, not only ``-e``) must carry hdloc.memory, hdloc._core, ...: the
    setuptools package list of pyproject.toml finds every folder with an ``__init__.py``."""
    import fnmatch
    import tomllib

    root = Path(__file__).resolve().parents[2]
    include = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]["include"]
    folders = {
        ".".join(p.parent.relative_to(root).parts)
        for top in ("hdloc", "sim_worlds", "envs")
        for p in (root / top).rglob("__init__.py")
    }
    missing = sorted(f for f in folders if not any(fnmatch.fnmatchcase(f, pat) for pat in include))
    assert "hdloc.memory" in folders and not missing, f"not shipped: {missing}"


def _renamed():
    from hdloc.comparison import GlobalHistogram, OrbBagOfWords, SeqSLAM
    from hdloc.memory import FrameMemory, PatchMemory
    from hdloc.novelty import MovedObjectDetector, NovelObjectDetector

    rows = [
        (PatchMemory, "fit_frames", "fit"),
        (PatchMemory, "distances_frame", "distances"),
        (FrameMemory, "fit_frames", "fit"),
        (FrameMemory, "match_frame", "match"),
        (NovelObjectDetector, "score_frame", "scores"),
        (NovelObjectDetector, "step_frame", "step"),
        (MovedObjectDetector, "step_frame", "step"),
        (hdloc.NoveltyMonitor, "memory", "patches_"),
        (hdloc.NoveltyMonitor, "places", "frames_"),
        (hdloc.NoveltyMonitor, "tracker", "tracker_"),
    ]
    rows += [(hdloc.PlaceRecognizer, f"{v}_descriptors", f"{v}_features") for v in ("fit", "update", "match", "decode")]
    rows += [
        (c, f"{v}_described", f"{v}_features")
        for c in (GlobalHistogram, OrbBagOfWords, SeqSLAM)
        for v in ("fit", "predict", "scores")
    ]
    return rows


@pytest.mark.parametrize("cls,old,new", _renamed(), ids=lambda v: getattr(v, "__name__", v))
def test_an_old_spelling_fails_naming_the_new_one(cls, old, new):
    with pytest.raises(AttributeError, match=rf"{cls.__name__}\.{old} is now {cls.__name__}\.{new}"):
        getattr(cls, old)
    assert not hasattr(cls, old)
    assert new.endswith("_") or callable(getattr(cls, new))


def test_one_idiom_fit_match_step_take_frames_their_features_twins_the_rest():
    """No public class keeps another suffix scheme for precomputed input (``*_frame``, ``*_described``,
    ``*_descriptors``), and each ``*_features`` method has its frame twin."""
    from hdloc._core.renamed import Renamed

    seen = 0
    for sub in SUBPACKAGES:
        mod = importlib.import_module(f"hdloc.{sub}")
        for name in mod.__all__:
            cls = getattr(mod, name)
            if not isinstance(cls, type):
                continue
            for attr, value in vars(cls).items():
                if attr.startswith("_") or isinstance(value, Renamed) or not callable(value):
                    continue
                assert not re.search(r"_(frame|described|descriptors)$", attr), f"{name}.{attr}"
                twin = attr.removesuffix("_features")
                if twin != attr and twin in ("fit", "match", "step", "update", "scores", "predict", "distances"):
                    assert callable(getattr(cls, twin, None)), f"{name}.{attr} has no {twin}"
                    seen += 1
    assert seen >= 10


def test_frames_and_features_given_to_the_other_method_are_told_where_they_go(rng):
    from conftest import blocky_frame

    from hdloc.memory import FrameMemory, PatchMemory
    from hdloc.novelty import MovedObjectDetector, NovelObjectDetector

    class Model:  # what NovelObjectDetector reads of a model
        novelty_threshold_, info_, frame_shape_ = 0.5, hdloc.recognition.ModelInfo(), (120, 160)
        config = hdloc.LocationConfig()

    frames = [blocky_frame(rng) for _ in range(12)]
    mem = PatchMemory().fit(frames, calibrate=False)
    feats = [mem.features(f) for f in frames]
    with pytest.raises(hdloc.InputTypeError, match="fit_features"):
        PatchMemory().fit(feats)
    with pytest.raises(hdloc.InputTypeError, match="go to fit"):
        PatchMemory().fit_features(frames)
    with pytest.raises(hdloc.InputTypeError, match="fit_features"):
        FrameMemory().fit(feats)
    with pytest.raises(hdloc.InputTypeError, match="go to fit"):
        FrameMemory(mem, calibrate=False).fit_features(frames)
    with pytest.raises(hdloc.InputTypeError, match="_features"):
        mem.distances(feats[0])
    with pytest.raises(hdloc.InputTypeError, match="step_distances"):
        NovelObjectDetector(Model()).step(np.zeros((10, 10), np.float32))
    with pytest.raises(hdloc.InputTypeError, match="step_labels"):
        MovedObjectDetector(3).step(np.zeros((10, 10), np.int64))
    with pytest.raises(hdloc.InputTypeError, match=r"LocationModel\(config, seed=\.\.\., threads=\.\.\.\)"):
        hdloc.LocationModel().fit(frames, 0)
    with pytest.raises(hdloc.InputTypeError, match=r"NoveltyMonitor\(memory=\) is now NoveltyMonitor\(patches=\)"):
        hdloc.NoveltyMonitor(Model(), memory=mem)
    for where in (hdloc, hdloc.recognition):
        with pytest.raises(AttributeError, match=r"load_places is now .*PlaceRecognizer\.load"):
            _ = where.load_places
