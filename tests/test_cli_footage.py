"""``hdloc train`` and ``hdloc evaluate`` on real footage (the Gardens Point traversals kept in
tests/data): the place-recognition way, its figures, and when a score means little."""

import json
from pathlib import Path

import pytest

from hdloc.cli import main

#: the Gardens Point traversals kept for tests (tests/data/gardens_point)
GARDENS = Path(__file__).parent / "data" / "gardens_point"


@pytest.fixture(scope="module")
def gardens_model(tmp_path_factory):
    """``hdloc train`` on a folder of Gardens Point images (day_left), trained once for the module."""
    root = tmp_path_factory.mktemp("gardens")
    assert main(["train", str(GARDENS / "day_left"), "--out", str(root / "m.npz")]) == 0
    return root / "m.npz"


def _gardens_pair(tmp_path, frames: int | None = None):
    """Copies of day_left (the reference) and day_right (the query) — their first ``frames`` images
    when given — for a test to write into."""
    import shutil

    pair = tmp_path / "ref", tmp_path / "query"
    for name, folder in zip(("day_left", "day_right"), pair):
        folder.mkdir()
        for p in sorted((GARDENS / name).glob("*.jpg"))[:frames]:
            shutil.copy(p, folder / p.name)
    return pair


def test_correspondence_evaluation_on_a_real_pair(tmp_path, capsys, gardens_model):
    """``hdloc train REF`` on a folder of images, then ``hdloc evaluate --reference``: every method
    on the same frames, figures in metrics.json, the best named; then with labels.csv."""
    ref, query = _gardens_pair(tmp_path)
    model = gardens_model
    rep = tmp_path / "rep"
    args = ["evaluate", "--model", str(model), str(query), "--reference", str(ref), "--tolerance", "3"]
    assert main(args + ["--report", str(rep)]) == 0
    m = json.loads((rep / "metrics.json").read_text())
    res = m["queries"][str(query)]["methods"]
    assert {"hdloc places", "hdloc places, single frames", "the thesis's A_j", "SeqSLAM-style sequences"} <= set(res)
    for name, r in res.items():
        assert r["region_accuracy"] is not None and 0 <= r["region_accuracy"] <= 1, name
        if name != "the thesis's A_j":
            assert 0 <= r["recall_at_1"] <= r["recall_at_5"] <= 1 and 0 <= r["pr_auc"] <= 1, name
    assert res["hdloc places"]["recall_at_1"] >= 0.9
    assert m["best"] == max(res, key=lambda k: res[k]["recall_at_1"] or -1)
    assert "<- best" in capsys.readouterr().out
    # labels.csv: the two halves of the stretch as two places
    for d in (ref, query):
        names = sorted(p.name for p in d.glob("*.jpg"))
        (d / "labels.csv").write_text(
            "frame,label\n" + "".join(f"{n},{'a' if k < 20 else 'b'}\n" for k, n in enumerate(names))
        )
    assert main(args) == 0
    assert "by labels.csv" in capsys.readouterr().out
    (query / "labels.csv").unlink()
    assert main(args) == 2
    assert "only one of" in capsys.readouterr().err


def test_correspondence_says_when_a_score_means_little(tmp_path, capsys, gardens_model):
    """#41's silent wrong results: a one-image reference or a tolerance as long as the reference
    gave recall@1 1.000 without a word; labels.csv files a spreadsheet writes, or gets wrong."""
    import shutil

    (ref, query), one = _gardens_pair(tmp_path, frames=20), tmp_path / "one"  # 20 frames say it all
    one.mkdir()
    first = sorted(ref.glob("*.jpg"))[0]
    shutil.copy(first, one / first.name)
    model = gardens_model
    capsys.readouterr()
    rep = tmp_path / "rep"
    assert main(["evaluate", "--model", str(model), str(query), "--reference", str(one), "--report", str(rep)]) == 0
    err = capsys.readouterr().err
    assert "the reference has 1 frames" in err and "constant answer" in err
    warnings = json.loads((rep / "metrics.json").read_text())["queries"][str(query)]["warnings"]
    assert len(warnings) >= 2
    assert main(["evaluate", "--model", str(model), str(query), "--reference", str(ref), "--tolerance", "100000"]) == 0
    assert "--tolerance 100000 makes" in capsys.readouterr().err
    assert main(["evaluate", "--model", str(model), str(query), "--reference", str(ref)]) == 0
    assert "warning" not in capsys.readouterr().err  # a fair pair: nothing to say

    def labels(d, rows, encoding="utf-8", bom=False):
        text = "frame,label\n" + "".join(f"{f},{lab}\n" for f, lab in rows)
        (d / "labels.csv").write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode(encoding))

    names = {d: sorted(p.name for p in d.glob("*.jpg")) for d in (ref, query)}
    for d in (ref, query):
        labels(d, [(n, "a" if k < 10 else "b") for k, n in enumerate(names[d])], bom=True)
    assert (
        main(["evaluate", "--model", str(model), str(query), "--reference", str(ref)]) == 0
    )  # a byte-order mark is fine
    assert "by labels.csv" in capsys.readouterr().out
    bad = {
        "not UTF-8": [(n, "café") for n in names[query]],
        "given twice": [(names[query][0], "a")] + [(n, "a") for n in names[query]],
        "blank label": [(n, "" if k == 3 else "a") for k, n in enumerate(names[query])],
        "no frame '²'": [("²", "a")] + [(n, "a") for n in names[query]],
    }
    for words, rows in bad.items():
        labels(query, rows, encoding="latin-1" if words == "not UTF-8" else "utf-8")
        assert main(["evaluate", "--model", str(model), str(query), "--reference", str(ref)]) == 2, words
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err
    labels(query, [(n, "c") for n in names[query]])
    assert main(["evaluate", "--model", str(model), str(query), "--reference", str(ref), "--tolerance", "2"]) == 0
    err = capsys.readouterr().err
    assert "occur nowhere in the reference" in err and "--tolerance is not used" in err


@pytest.mark.slow  # eight commands in their own processes; the same cases run in-process by default
def test_evaluation_warnings_and_label_errors_through_the_command(tmp_path, gardens_model):
    """#41's silent wrong results and labels.csv refusals, through ``python -m hdloc`` in a subprocess:
    the real stderr and exit status (warnings with rc 0, a bad labels.csv one line with rc 2)."""
    import shutil
    import subprocess
    import sys

    (ref, query), one = _gardens_pair(tmp_path, frames=20), tmp_path / "one"
    one.mkdir()
    first = sorted(ref.glob("*.jpg"))[0]
    shutil.copy(first, one / first.name)

    def hdloc(*args):
        cmd = [sys.executable, "-m", "hdloc", "evaluate", "--model", str(gardens_model), str(query), *map(str, args)]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300)

    short = hdloc("--reference", one)
    assert short.returncode == 0 and "the reference has 1 frames" in short.stderr and "Traceback" not in short.stderr
    wide = hdloc("--reference", ref, "--tolerance", "100000")
    assert wide.returncode == 0 and "--tolerance 100000 makes" in wide.stderr
    names = sorted(p.name for p in query.glob("*.jpg"))

    def labels(d, rows, encoding="utf-8", bom=False):
        text = "frame,label\n" + "".join(f"{f},{lab}\n" for f, lab in rows)
        (d / "labels.csv").write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode(encoding))

    for d in (ref, query):  # what a spreadsheet writes: a byte-order mark is fine
        labels(d, [(n, "a" if k < 10 else "b") for k, n in enumerate(names)], bom=True)
    ok = hdloc("--reference", ref)
    assert ok.returncode == 0 and "by labels.csv" in ok.stdout, ok.stderr
    bad = {
        "not UTF-8": ([(n, "café") for n in names], "latin-1"),
        "given twice": ([(names[0], "a")] + [(n, "a") for n in names], "utf-8"),
        "blank label": ([(n, "" if k == 3 else "a") for k, n in enumerate(names)], "utf-8"),
        "no frame '²'": ([("²", "a")] + [(n, "a") for n in names], "utf-8"),
    }
    for words, (rows, encoding) in bad.items():
        labels(query, rows, encoding)
        proc = hdloc("--reference", ref)
        lines = [x for x in proc.stderr.splitlines() if x.strip()]
        assert proc.returncode == 2 and len(lines) == 1 and words in lines[0], (words, proc.stderr)
    labels(query, [(n, "c") for n in names])  # labels the reference lacks, and a tolerance they make moot
    moot = hdloc("--reference", ref, "--tolerance", "2")
    assert moot.returncode == 0 and "occur nowhere in the reference" in moot.stderr
    assert "--tolerance is not used" in moot.stderr


def test_train_sets_the_place_memory_for_footage_from_another_lane(tmp_path, capsys):
    """``hdloc train --shift N --mirror``: the place memory saved with the model compares moved views
    and mirror images; a shift the cells cannot hold is one line and exit status 2, and writes nothing."""
    import hdloc

    out = tmp_path / "m.npz"
    assert main(["train", str(GARDENS / "day_left"), "--out", str(out), "--shift", "1", "--mirror"]) == 0
    cfg = hdloc.load_model(out).places_.config
    assert (cfg.shift, cfg.mirror) == (1, True)
    bad = tmp_path / "bad.npz"
    capsys.readouterr()
    assert main(["train", str(GARDENS / "day_left"), "--out", str(bad), "--shift", "9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "PlaceConfig.shift" in err[0] and not bad.exists()
