"""The public API: the workflow at the top, each stage's names in its subpackage, nothing private in the README."""

import importlib
import re
from pathlib import Path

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
