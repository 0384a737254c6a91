"""The public API: the workflow at the top, each stage's names in its subpackage, nothing private in the README."""

import importlib
import re
from pathlib import Path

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
    # older top-level names still resolve, to the object of their subpackage
    for name, home in hdloc._ELSEWHERE.items():
        mod = importlib.import_module(f"hdloc.{home}")
        assert name in mod.__all__ and getattr(hdloc, name) is getattr(mod, name), name


def test_the_readme_touches_no_private_name():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = "\n".join(re.findall(r"```python\n(.*?)```", text, re.S))
    assert code
    assert not re.findall(r"\bhdloc(?:\.\w+)*\._\w+", code)
    assert "SEARCH_THREADS" not in code
