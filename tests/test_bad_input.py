"""The bad-input table: one row per careless or hostile input of the reliability issue. Each row
runs a command in-process (a sample of them also through ``python -m hdloc`` in a subprocess) and
asserts its exit code, one line on stderr holding the expected words, no traceback, and that nothing
outside what the command writes changed."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from hdloc.cli import main

TOUR = ["--frames", "60", "--width", "96", "--height", "64", "--route", "partial", "--no-progress"]


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    """A tour and a model trained on it, copied into every row's sandbox."""
    root = tmp_path_factory.mktemp("base")
    args = ["--frames", "110", "--width", "128", "--height", "96", "--route", "partial", "--no-progress"]
    assert main(["tour", *args, "--out", str(root / "tour")]) == 0
    assert main(["train", str(root / "tour"), "--out", str(root / "model.npz")]) == 0
    return root


def _snapshot(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# ------------------------------------------------------------------ rewriting inputs
def _model(sb: Path, meta=None, arrays=None, name="bad.npz") -> str:
    """A copy of the sandbox's model with its JSON header and/or arrays changed."""
    with np.load(sb / "model.npz") as z:
        a = {k: z[k] for k in z.files}
    header = json.loads(a["meta_json"].tobytes())
    if meta is not None:
        header = meta(header)
    a["meta_json"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    if arrays is not None:
        arrays(a)
    np.savez(sb / name, **a)
    return str(sb / name)


def _without(key):
    def f(h):
        h.pop(key)
        return h

    return f


def _set(key, value):
    def f(h):
        h[key] = value
        return h

    return f


def _garbage_member(sb: Path) -> str:
    import zipfile

    src, dst = sb / "model.npz", sb / "bad.npz"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            zout.writestr(item, b"\x93NUMPY garbage" if item.filename == "percepts.npy" else data)
    return str(dst)


def _meta(sb: Path, change) -> str:
    p = sb / "tour" / "meta.json"
    meta = json.loads(p.read_text())
    out = change(meta)
    p.write_bytes(out if isinstance(out, bytes) else json.dumps(out).encode())
    return str(sb / "tour")


def _truth(sb: Path, change) -> str:
    p = sb / "tour" / "truth.csv"
    p.write_text(change(p.read_text()))
    return str(sb / "tour")


def _swap_rows(text: str) -> str:
    lines = text.splitlines(keepends=True)
    lines[2], lines[3] = lines[3], lines[2]
    return "".join(lines)


def _interrupted(sb: Path, spec: dict) -> str:
    d = sb / "stub"
    (d / "frames").mkdir(parents=True)
    (d / "spec.json").write_text(json.dumps(spec))
    return str(d)


def _empty_dir(sb) -> str:
    p = Path(sb) / "empty_footage"
    p.mkdir(exist_ok=True)
    return str(p)


def _images(sb: Path, bad: bool = False) -> str:
    d = sb / "imgs"
    d.mkdir()
    for i in range(25):
        cv2.imwrite(str(d / f"{i}.png"), np.full((96, 128, 3), 8 * i, np.uint8))
    if bad:
        (d / "7.png").write_bytes(b"not a png")
    return str(d)


def _model_dir(sb):
    (sb / "adir.npz").mkdir()
    return str(sb / "adir.npz")


def _foreign_report(sb):
    (sb / "rep").mkdir()
    (sb / "rep" / "notes.txt").write_text("mine")
    return str(sb / "rep")


M = "model.npz"
# id: (argv builder given the sandbox, expected exit code, words on the one stderr line)
CASES = {
    # the tour spec, checked before any directory is made
    "tour unknown route": (lambda sb: ["tour", *TOUR, "--route", "nope", "--out", f"{sb}/t"], 2, "unknown route"),
    "tour unknown world": (lambda sb: ["tour", *TOUR, "--world", "mars", "--out", f"{sb}/t"], 2, "unknown world"),
    "tour --out under a file": (lambda sb: ["tour", *TOUR, "--out", f"{sb}/{M}/t"], 2, "is a file, not a folder"),
    "tour a building's missing route": (
        lambda sb: ["tour", *TOUR, "--world", "thesis_building", "--out", f"{sb}/t"],
        2,
        "building of several floors",
    ),
    "tour a building of five floors": (
        lambda sb: ["tour", *TOUR, "--world", "procedural-1-building5", "--out", f"{sb}/t"],
        2,
        "2 to 4 floors",
    ),
    "tour objects in a building": (
        lambda sb: [
            "tour",
            *TOUR[:-3],
            "--world",
            "thesis_building",
            "--route",
            "lift_up",
            "--object",
            "chair:5:0",
            "--no-progress",
            "--out",
            f"{sb}/t",
        ],
        2,
        "not yet",
    ),  # fmt: skip
    "tour unknown day": (lambda sb: ["tour", *TOUR, "--day", "polar", "--out", f"{sb}/t"], 2, "unknown day"),
    "tour object syntax": (lambda sb: ["tour", *TOUR, "--object", "cone:1", "--out", f"{sb}/t"], 2, "KIND:X:Y"),
    "tour object kind": (
        lambda sb: ["tour", *TOUR, "--object", "spaceship:1:0", "--out", f"{sb}/t"],
        2,
        "unknown object kind",
    ),
    "tour object not a number": (
        lambda sb: ["tour", *TOUR, "--object", "cone:x:0", "--out", f"{sb}/t"],
        2,
        "KIND:X:Y",
    ),
    "tour negative frames per metre": (
        lambda sb: ["tour", *TOUR, "--frames-per-metre", "-1", "--out", f"{sb}/t"],
        2,
        "frames_per_metre",
    ),
    "tour nan frames per metre": (
        lambda sb: ["tour", *TOUR, "--frames-per-metre", "nan", "--out", f"{sb}/t"],
        2,
        "frames_per_metre",
    ),
    "tour negative seed": (lambda sb: ["tour", *TOUR, "--seed", "-1", "--out", f"{sb}/t"], 2, "seed"),
    "tour more frames than the route": (
        lambda sb: ["tour", *TOUR, "--frames", "100000", "--out", f"{sb}/t"],
        2,
        "ask for at most",
    ),
    "tour --out is a file": (lambda sb: ["tour", *TOUR, "--out", f"{sb}/{M}"], 2, "is a file"),
    "tour --out holds a tour": (lambda sb: ["tour", *TOUR, "--out", f"{sb}/tour"], 2, "complete tour"),
    "tour --out holds other files": (lambda sb: ["tour", *TOUR, "--out", str(sb)], 2, "not a tour"),
    # train
    "train missing tour": (lambda sb: ["train", f"{sb}/nope", "--out", f"{sb}/m2.npz"], 2, "no tour"),
    "train --out is a directory": (lambda sb: ["train", f"{sb}/tour", "--out", str(sb)], 2, "is a directory"),
    "train --out exists": (lambda sb: ["train", f"{sb}/tour", "--out", f"{sb}/{M}"], 2, "exists"),
    # refused before the training, naming the user's path (the temporary file's name was in the message)
    "train --out under a file": (
        lambda sb: ["train", f"{sb}/tour", "--out", f"{sb}/{M}/m2.npz"],
        2,
        "is a file, not a folder",
    ),
    "evaluate --report where no file can be made": (  # /proc takes no new files, even from root
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", f"{sb}/tour", "--report", "/proc/hdloc-report"],
        2,
        "cannot write /proc/hdloc-report",
    ),
    "train negative seed": (
        lambda sb: ["train", f"{sb}/tour", "--out", f"{sb}/m2.npz", "--seed", "-1"],
        2,
        "--seed",
    ),
    "train unreadable image": (
        lambda sb: ["train", _images(sb, bad=True), "--out", f"{sb}/m2.npz"],
        2,
        "cannot read image",
    ),
    # model files, well-formed zip or not
    "model missing": (lambda sb: ["recognize", "--model", f"{sb}/none.npz", f"{sb}/tour"], 2, "no model file"),
    "model is a directory": (lambda sb: ["recognize", "--model", _model_dir(sb), f"{sb}/tour"], 2, "directory"),
    "model random bytes": (
        lambda sb: [
            "recognize",
            "--model",
            str((sb / "r.npz").write_bytes(np.random.default_rng(0).bytes(4000)) and sb / "r.npz"),
            f"{sb}/tour",
        ],
        2,
        "not an .npz archive",
    ),
    "model header a list": (
        lambda sb: ["recognize", "--model", _model(sb, meta=lambda h: [h]), f"{sb}/tour"],
        2,
        "must be an object",
    ),
    "model header without config": (
        lambda sb: ["recognize", "--model", _model(sb, meta=_without("config")), f"{sb}/tour"],
        2,
        "'config'",
    ),
    "model header config not a config": (
        lambda sb: ["recognize", "--model", _model(sb, meta=_set("config", {"percepts": {"k": "many"}})), f"{sb}/tour"],
        2,
        "'config'",
    ),
    "model header without frame_shape": (
        lambda sb: ["recognize", "--model", _model(sb, meta=_without("frame_shape")), f"{sb}/tour"],
        2,
        "'frame_shape'",
    ),
    "model header frame_shape too small": (
        lambda sb: ["recognize", "--model", _model(sb, meta=_set("frame_shape", [10, 10])), f"{sb}/tour"],
        2,
        "'frame_shape'",
    ),
    "model header without n_regions": (
        lambda sb: ["recognize", "--model", _model(sb, meta=_without("n_regions")), f"{sb}/tour"],
        2,
        "'n_regions'",
    ),
    "model info of the wrong type": (
        lambda sb: ["recognize", "--model", _model(sb, meta=_set("info", {"n_tours": "two"})), f"{sb}/tour"],
        2,
        "'info'",
    ),
    "model frame_region out of range": (
        lambda sb: [
            "recognize",
            "--model",
            _model(sb, arrays=lambda a: a.update(frame_region=np.full(110, 99))),
            f"{sb}/tour",
        ],
        2,
        "'frame_region'",
    ),
    "model format_version a string": (
        lambda sb: ["recognize", "--model", _model(sb, meta=_set("format_version", "1")), f"{sb}/tour"],
        2,
        "version '1'",
    ),
    "model garbage member": (lambda sb: ["recognize", "--model", _garbage_member(sb), f"{sb}/tour"], 2, "readable"),
    "model borders out of range": (
        lambda sb: [
            "recognize",
            "--model",
            _model(sb, arrays=lambda a: a.update(borders=np.array([10_000]))),
            f"{sb}/tour",
        ],
        2,
        "'borders'",
    ),
    "model percept_counts of the wrong shape": (
        lambda sb: [
            "recognize",
            "--model",
            _model(sb, arrays=lambda a: a.update(percept_counts=np.zeros(a["percepts"].shape[0] + 3, np.int64))),
            f"{sb}/tour",
        ],
        2,
        "'percept_counts'",
    ),
    "model negative tours": (
        lambda sb: ["recognize", "--model", _model(sb, arrays=lambda a: a.update(tours=-a["tours"] - 1)), f"{sb}/tour"],
        2,
        "'tours'",
    ),
    "model NaN percepts": (
        lambda sb: [
            "recognize",
            "--model",
            _model(sb, arrays=lambda a: a.update(percepts=a["percepts"] * np.nan)),
            f"{sb}/tour",
        ],
        2,
        "NaN",
    ),
    # tour metadata and ground truth
    "meta.json a list": (lambda sb: ["evaluate", "--model", f"{sb}/{M}", _meta(sb, lambda m: [m])], 2, "JSON object"),
    "meta.json without n_frames": (
        lambda sb: [
            "evaluate",
            "--model",
            f"{sb}/{M}",
            _meta(sb, lambda m: {k: v for k, v in m.items() if k != "n_frames"}),
        ],
        2,
        "'n_frames'",
    ),
    "meta.json n_frames a string": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _meta(sb, lambda m: m | {"n_frames": "60"})],
        2,
        "'n_frames'",
    ),
    "meta.json not UTF-8": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _meta(sb, lambda m: b'{"format": "\xff\xfe"}')],
        2,
        "UTF-8",
    ),
    "meta.json not JSON": (lambda sb: ["evaluate", "--model", f"{sb}/{M}", _meta(sb, lambda m: b"{")], 2, "JSON"),
    "truth.csv cut mid-row": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _truth(sb, lambda t: t[: t.index("\n", 400) - 30])],
        2,
        "truth.csv line",
    ),
    "truth.csv hallway column renamed": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _truth(sb, lambda t: t.replace("hallway", "corridor", 1))],
        2,
        "'hallway'",
    ),
    "truth.csv rows out of order": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _truth(sb, _swap_rows)],
        2,
        "out of order",
    ),
    "interrupted tour": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _interrupted(sb, {"world": "thesis_floor3", "route": "loop"})],
        2,
        "--resume",
    ),
    "interrupted recording": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _interrupted(sb, {"episode": 1, "seed": 0})],
        2,
        "cannot be resumed",
    ),
    "evaluate images without truth": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", _images(sb)],
        2,
        "no ground truth",
    ),
    # values and outputs
    "experiment --workers 0": (lambda sb: ["experiment", "--out", f"{sb}/e", "--workers", "0"], 2, "--workers"),
    "experiment --workers -3": (lambda sb: ["experiment", "--out", f"{sb}/e", "--workers", "-3"], 2, "--workers"),
    "experiment --frames 0": (lambda sb: ["experiment", "--out", f"{sb}/e", "--frames", "0"], 2, "--frames"),
    "experiment unknown world": (lambda sb: ["experiment", "--out", f"{sb}/e", "--world", "mars"], 2, "unknown world"),
    "experiment --real missing": (
        lambda sb: ["experiment", "--out", f"{sb}/e", "--real", f"{sb}/no_such_footage"],
        2,
        "no such folder",
    ),
    "experiment --real without frames": (
        lambda sb: ["experiment", "--out", f"{sb}/e", "--real", _empty_dir(sb)],
        2,
        "no images",
    ),
    "evaluate negative tolerance": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", f"{sb}/tour", "--reference", f"{sb}/tour", "--tolerance", "-1"],
        2,
        "--tolerance",
    ),
    "evaluate --report holds other files": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", f"{sb}/tour", "--report", _foreign_report(sb)],
        2,
        "exists and is not empty",
    ),
    "evaluate --report is a file": (
        lambda sb: ["evaluate", "--model", f"{sb}/{M}", f"{sb}/tour", "--report", f"{sb}/{M}"],
        2,
        "is a file",
    ),
    "recognize --out is a directory": (
        lambda sb: ["recognize", "--model", f"{sb}/{M}", f"{sb}/tour", "--out", str(sb)],
        2,
        "is a directory",
    ),
    "recognize --out exists": (
        lambda sb: ["recognize", "--model", f"{sb}/{M}", f"{sb}/tour", "--out", f"{sb}/{M}"],
        2,
        "exists",
    ),
    "novelty --report is a file": (
        lambda sb: ["novelty", "--model", f"{sb}/{M}", f"{sb}/tour", "--report", f"{sb}/{M}"],
        2,
        "is a file",
    ),
    "novelty --report is --save-monitor": (
        lambda sb: [
            "novelty",
            "--model",
            f"{sb}/{M}",
            f"{sb}/tour",
            "--report",
            f"{sb}/o",
            "--save-monitor",
            f"{sb}/o",
        ],
        2,
        "name the same place",
    ),
    "novelty --save-monitor onto the user's folder": (
        lambda sb: ["novelty", "--model", f"{sb}/{M}", f"{sb}/tour", "--save-monitor", _user_folder(sb), "--force"],
        2,
        "is not a saved monitor",
    ),
}


def _user_folder(sb: Path) -> str:
    (sb / "mine").mkdir()
    (sb / "mine" / "notes.txt").write_text("keep")
    return str(sb / "mine")


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_input(case, base, tmp_path, capsys):
    sb = tmp_path / "sb"
    shutil.copytree(base, sb)
    build, rc, words = CASES[case]
    argv = build(sb)
    before = _snapshot(tmp_path)
    capsys.readouterr()
    got = main(argv)
    err = capsys.readouterr().err
    # progress bars (tqdm's "[00:00, ...]") may come before the error: the rest is one line
    lines = [line for line in err.splitlines() if line.strip() and not re.search(r"\[\d\d:\d\d", line)]
    assert got == rc, err
    assert "Traceback" not in err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert words in lines[0], lines[0]
    assert _snapshot(tmp_path) == before, "the command changed files it did not write"


#: rows run again through the installed command in a subprocess: one or more per command, the issue's own
#: cases among them (the real exit status, the real stderr, no state carried over from other tests)
THROUGH_THE_COMMAND = (
    "tour unknown world",
    "train negative seed",
    "model random bytes",
    "meta.json not UTF-8",
    "interrupted tour",
    "evaluate negative tolerance",
    "experiment --workers 0",
    "recognize --out exists",
    "train --out under a file",
    "evaluate --report where no file can be made",
    "novelty --report is --save-monitor",
    "novelty --save-monitor onto the user's folder",
)


@pytest.mark.parametrize("case", THROUGH_THE_COMMAND, ids=THROUGH_THE_COMMAND)
def test_bad_input_through_the_command(case, base, tmp_path):
    sb = tmp_path / "sb"
    shutil.copytree(base, sb)
    build, rc, words = CASES[case]
    argv = build(sb)
    before = _snapshot(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "hdloc", *argv], capture_output=True, text=True, timeout=300)
    lines = [line for line in proc.stderr.splitlines() if line.strip() and not re.search(r"\[\d\d:\d\d", line)]
    assert proc.returncode == rc, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert words in lines[0], lines[0]
    assert _snapshot(tmp_path) == before, "the command changed files it did not write"


def test_a_failed_tour_does_not_block_its_fix(tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["tour", *TOUR, "--route", "nope", "--out", str(out)]) == 2
    assert not out.exists()
    assert main(["tour", *TOUR[:-1], "--frames", "3", "--out", str(out), "--no-progress"]) == 0
    assert (out / "meta.json").exists()


def test_a_truncated_video_is_read_with_a_warning(base, tmp_path, capsys):
    video = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (128, 96))
    rng = np.random.default_rng(0)
    for _ in range(20):
        w.write(rng.integers(0, 255, (96, 128, 3), dtype=np.uint8))
    w.release()
    data = video.read_bytes()
    video.write_bytes(data[: len(data) // 5])
    capsys.readouterr()
    assert main(["recognize", "--model", str(base / M), str(video), "--out", str(tmp_path / "r.csv")]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and "header announces 20" in err and "Traceback" not in err
    rows = (tmp_path / "r.csv").read_text().strip().splitlines()
    assert 1 < len(rows) < 21  # the frames decoded, header included


def test_image_folders_are_read_in_numeric_order(tmp_path):
    from sim_worlds import read_tour

    for i in (10, 2, 1, 33, 3):
        cv2.imwrite(str(tmp_path / f"{i}.png"), np.full((20, 20, 3), i, np.uint8))
    t = read_tour(tmp_path)
    assert [int(f[0, 0, 0]) for f in t.frames()] == [1, 2, 3, 10, 33]


def test_ctrl_c_is_one_line_with_the_resume_hint(tmp_path, capsys, monkeypatch):
    import sim_worlds.tours.generator

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim_worlds.tours.generator, "write_tour", interrupted)
    assert main(["tour", *TOUR, "--out", str(tmp_path / "t")]) == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err and f"--resume --out {tmp_path / 't'}" in err and err.count("\n") == 1


def test_an_internal_bug_keeps_its_traceback(base, monkeypatch):
    """Only input errors become one line: a bug inside hdloc still raises."""
    import hdloc.cli.recognize

    def bug(*a, **k):
        raise TypeError("a bug")

    monkeypatch.setattr(hdloc.cli.recognize, "cmd_recognize", bug)
    with pytest.raises(TypeError, match="a bug"):
        main(["recognize", "--model", str(base / M), str(base / "tour")])


def _run(args, env):
    import os

    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, env={**os.environ, **env}, timeout=300
    )


def test_a_bad_mujoco_gl_breaks_only_rendering(base, tmp_path):
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    for i in range(3):
        cv2.imwrite(str(imgs / f"{i}.jpg"), np.full((96, 128, 3), 40 * i, np.uint8))
    bogus = {"MUJOCO_GL": "bogus"}
    r = _run(["-m", "hdloc", "recognize", "--model", str(base / M), str(imgs)], bogus)
    assert r.returncode == 0, r.stderr
    r = _run(["-m", "sim_worlds", "list"], bogus)
    assert r.returncode == 0 and "thesis_floor3" in r.stdout, r.stderr
    r = _run(["-m", "hdloc", "tour", *TOUR, "--out", str(tmp_path / "t")], bogus)
    assert r.returncode == 2 and "MUJOCO_GL='bogus'" in r.stderr and "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and not (tmp_path / "t").exists()


_KILLED_RUN = """
import os, signal, sys
from hdloc.studies.outputs import OutputDir, write_json
from hdloc.studies.reports.plots import write_image
import numpy as np
root = OutputDir(sys.argv[1], force=False).prepare()
write_json(root / "metrics.json", {"a": 1})
write_image(root / "pictures" / "map.png", np.zeros((8, 8, 3), np.uint8))
os.kill(os.getpid(), signal.SIGKILL)  # killed mid-run: close() never runs
"""


def test_force_after_a_killed_run_clears_only_what_that_run_wrote(tmp_path):
    """The reliability issue's first data loss: a run killed by SIGKILL, then the user adds files to
    its output folder, then ``--force``. Ownership is the journal's record, never file times: the
    user's files are refused and kept; once they are moved away, ``--force`` clears the killed run's."""
    from hdloc.errors import HdlocError
    from hdloc.studies.outputs import OutputDir

    out = tmp_path / "rep"
    proc = subprocess.run([sys.executable, "-c", _KILLED_RUN, str(out)], capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr
    listed = json.loads((out / ".hdloc-outputs.json").read_text())["files"]
    assert listed == ["metrics.json", "pictures/map.png"]  # complete up to the kill
    (out / "my_notes.txt").write_text("keep")
    (out / "photos").mkdir()
    (out / "photos" / "a.jpg").write_bytes(b"keep")
    with pytest.raises(HdlocError, match="did not write \\(my_notes.txt and 1 more\\)"):
        OutputDir(out, force=True).prepare()
    assert (out / "my_notes.txt").read_text() == "keep" and (out / "photos" / "a.jpg").read_bytes() == b"keep"
    assert (out / "metrics.json").exists()  # nothing was removed on the refusal
    (out / "my_notes.txt").unlink()
    (out / "photos" / "a.jpg").unlink()
    assert OutputDir(out, force=True).prepare() == out
    assert not (out / "metrics.json").exists() and not (out / "pictures").exists()


def test_a_file_written_during_a_run_by_someone_else_is_not_hdlocs(tmp_path):
    from hdloc.errors import HdlocError
    from hdloc.studies.outputs import OutputDir, write_json

    out = OutputDir(tmp_path / "rep", force=False)
    root = out.prepare()
    write_json(root / "metrics.json", {})
    (root / "notes.md").write_text("mine")  # the user's, while the run was going
    out.close()
    assert json.loads((root / ".hdloc-outputs.json").read_text())["files"] == ["metrics.json"]
    with pytest.raises(HdlocError, match="notes.md"):
        OutputDir(root, force=True).prepare()
    assert (root / "notes.md").read_text() == "mine"


def test_sweep_force_keeps_files_that_merely_share_a_name(tmp_path):
    """The second data loss: a resumed sweep's ``--force`` took ``results.csv.bak`` and
    ``figures/old_copy/`` for its own because of their names."""
    from hdloc.errors import HdlocError
    from hdloc.studies.outputs import OutputDir, write_json

    out = OutputDir(tmp_path / "sweep", force=False)
    root = out.prepare()
    write_json(root / "results.csv", {})
    out.record_folder(root / "tours" / "abc")
    (root / "tours" / "abc").mkdir(parents=True)
    (root / "tours" / "abc" / "0.png").write_bytes(b"x")  # written by a Ray worker, not the journal
    out.close()
    (root / "results.csv.bak").write_text("mine")
    (root / "figures" / "old_copy").mkdir(parents=True)
    (root / "figures" / "old_copy" / "a.png").write_bytes(b"mine")
    with pytest.raises(HdlocError, match="did not write"):
        OutputDir(root, force=True).prepare()
    assert (root / "results.csv.bak").read_text() == "mine" and (root / "figures" / "old_copy" / "a.png").exists()
    (root / "results.csv.bak").unlink()
    shutil.rmtree(root / "figures")
    OutputDir(root, force=True).prepare()
    assert not (root / "results.csv").exists() and not (root / "tours").exists()


def test_map_never_overwrites_without_force(tmp_path, capsys):
    from sim_worlds.__main__ import main as sim_main

    keep = tmp_path / "keep.png"
    keep.write_bytes(b"mine")
    assert sim_main(["map", "--out", str(keep)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err and keep.read_bytes() == b"mine"
    proc = subprocess.run(
        [sys.executable, "-m", "sim_worlds", "map", "--out", str(keep)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0 and "exists; pass --force" in proc.stderr
    assert keep.read_bytes() == b"mine"  # the command itself, in its own process, keeps the user's file
    assert sim_main(["map", "--out", str(keep), "--force"]) == 0
    assert cv2.imread(str(keep)) is not None and not list(tmp_path.glob(".*partial"))


def test_the_library_raises_its_own_input_errors():
    """The one error rule: bad input raises ``InputError`` (a ``ValueError``) or ``InputTypeError`` (a
    ``TypeError``), never a bare one, and never the base class itself; sim_worlds raises its own
    ``SpecError``. A new ``raise ValueError(`` anywhere in the packages fails here."""
    root = Path(__file__).resolve().parents[1]
    bare = re.compile(r"raise (ValueError|TypeError|HdlocError|SimWorldsError)\(")
    found = []
    for pkg in ("hdloc", "sim_worlds", "envs"):
        for p in sorted((root / pkg).rglob("*.py")):
            for k, line in enumerate(p.read_text().splitlines(), 1):
                if bare.search(line) and not line.lstrip().startswith("#"):
                    found.append(f"{p.relative_to(root)}:{k}: {line.strip()}")
    allowed = {"sim_worlds/__main__.py"}  # a ValueError caught on the next line and re-raised as SpecError
    assert [f for f in found if f.split(":")[0] not in allowed] == []


def test_the_public_errors_module_names_the_rule():
    import hdloc
    import hdloc.errors as errors

    assert issubclass(errors.InputError, ValueError) and issubclass(errors.InputTypeError, TypeError)
    assert issubclass(errors.InputTypeError, errors.InputError) and issubclass(errors.InputError, errors.HdlocError)
    assert errors.NotFittedError is hdloc.NotFittedError
    with pytest.raises(errors.NotFittedError, match="this LocationModel is not trained yet"):
        hdloc.LocationModel().recognize(np.zeros((64, 64, 3), np.uint8))


def test_a_tour_folder_whose_name_is_not_utf8_trains(base, tmp_path):
    """OpenCV's own image reading crashed (SIGSEGV) on such a path: the bytes are read in Python."""
    import os

    bad = os.fsencode(str(tmp_path)) + b"/tour\xff"
    shutil.copytree(os.fsencode(str(base / "tour")), bad)
    out = tmp_path / "m.npz"
    proc = subprocess.run(
        [sys.executable, "-m", "hdloc", "train", os.fsdecode(bad), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr[-500:]
    assert out.is_file() and "wrote" in proc.stdout


def test_a_model_finds_its_training_tour_from_another_directory(base, tmp_path, monkeypatch, capsys):
    """#41: the model stored its training tour relative to where it was trained."""
    work = tmp_path / "work"
    shutil.copytree(base / "tour", work / "tourA")
    monkeypatch.chdir(work)
    assert main(["train", "tourA", "--out", "m.npz"]) == 0
    monkeypatch.chdir(tmp_path)
    assert main(["evaluate", "--model", "work/m.npz", "work/tourA"]) == 0
    (work / "tourA").rename(work / "moved")
    capsys.readouterr()
    assert main(["evaluate", "--model", "work/m.npz", "work/moved"]) == 2
    err = capsys.readouterr().err
    assert "which is not there" in err and "--train-tour" in err and len(err.strip().splitlines()) == 1
    assert main(["evaluate", "--model", "work/m.npz", "work/moved", "--train-tour", "work/moved"]) == 0
    # and the command itself, started in yet another directory
    (tmp_path / "elsewhere").mkdir()
    cmd = [sys.executable, "-m", "hdloc", "evaluate", "--model", "../work/m.npz", "../work/moved"]
    proc = subprocess.run(cmd, cwd=tmp_path / "elsewhere", capture_output=True, text=True, timeout=300)
    lines = [x for x in proc.stderr.splitlines() if x.strip() and not re.search(r"\[\d\d:\d\d", x)]
    assert proc.returncode == 2 and len(lines) == 1 and "--train-tour" in lines[0], proc.stderr


def test_a_closed_pipe_is_not_an_error(tmp_path):
    """``python -m sim_worlds list | head -1``: a BrokenPipeError traceback before. The reader closes
    its end before the command writes, so the write always meets a closed pipe."""
    r, w = os.pipe()
    os.close(r)
    proc = subprocess.run([sys.executable, "-m", "sim_worlds", "list"], stdout=w, stderr=subprocess.PIPE, text=True)
    os.close(w)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr
