"""Every code block of the README runs: the Python blocks in order in one namespace (smaller frames
and shorter tours than the README's, the same calls), the command lines through their parsers."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
#: the README's sizes and lengths, and the test's: the calls are the README's, the work smaller
SMALLER = [
    ('width=360, height=240), "tours/', 'width=160, height=120, frames=120, route="partial"), "tours/'),
    ("len(train), 360, 240)", "len(train), 160, 120)"),
    ("width=64, height=48", "width=160, height=120"),
    ("total_timesteps=20_000", "total_timesteps=128"),
    ("n_steps=256", "n_steps=64"),
]


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), re.S)


def test_the_readme_has_its_blocks():
    assert len(_blocks("python")) >= 5 and len(_blocks("bash")) >= 5


@pytest.mark.slow  # renders two tours and trains the thesis's model, the place memory and the monitor
def test_the_python_blocks_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HDLOC_CACHE", str(tmp_path / "cache"))  # fit_location_model's cache
    namespace: dict = {}
    later = []  # the Stable-Baselines3 block runs last, and only where the rl extra is installed
    for k, block in enumerate(_blocks("python")):
        for a, b in SMALLER:
            block = block.replace(a, b)
        if "stable_baselines3" in block:
            later.append((k, block))
            continue
        exec(compile(block, f"README.md python block {k}", "exec"), namespace)
    assert namespace["model"].n_regions >= 1 and Path("model.npz").is_file()
    assert namespace["r"].region in range(namespace["model"].n_regions)
    assert namespace["m"].label in set(namespace["train"].column("hallway"))  # a hallway's name
    assert namespace["nav"].observation_space.contains(namespace["nav"].reset(seed=0)[0])
    assert list((tmp_path / "cache" / "models").glob("*.npz"))  # fit_location_model kept its model
    if later:
        pytest.importorskip("stable_baselines3")
        for k, block in later:
            exec(compile(block, f"README.md python block {k}", "exec"), namespace)


def _commands() -> list[list[str]]:
    out = []
    for block in _blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("#")[0].strip()
            for part in line.split("&&"):
                words = shlex.split(part)
                if words[:1] == ["hdloc"] or words[:3] == ["python", "-m", "sim_worlds"]:
                    out.append(words)
    return out


@pytest.mark.parametrize("words", _commands(), ids=lambda w: " ".join(w[:4]))
def test_the_command_lines_parse(words):
    """Each command line of the README names a command and flags its parser knows."""
    if words[:2] == ["hdloc", "tour"]:  # sim_worlds' own command, under hdloc's name
        from sim_worlds.__main__ import build_parser

        argv = words[1:]
    elif words[0] == "hdloc":
        from hdloc.cli import build_parser

        argv = words[1:]
    else:
        from sim_worlds.__main__ import build_parser

        argv = words[3:]
    build_parser().parse_args(argv)
