"""``hdloc sweep`` and ``run_sweep``: the grid of cells, the tour cache, results and bad input; on
local Ray, a tiny sweep against the same cells run one by one, interrupted and resumed."""

import csv
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from hdloc.cli import main
from hdloc.errors import HdlocError
from hdloc.studies.reports.sweep import summarise, write_results
from hdloc.studies.sweep import Cell, SweepConfig, cell_file, parse_days, parse_worlds, run_cell, run_sweep, tour_specs

TIMINGS = {"run_id", "node", "pid", "worker_peak_kb", "render_s", "cell_s"}


def _results(row: dict) -> dict:
    """A row without what differs between two runs of the same cell: timings and where it ran."""
    return {k: v for k, v in row.items() if k not in TIMINGS and not k.endswith(("_s", "_ms_per_frame"))}


def test_worlds_days_and_cells():
    assert parse_worlds("thesis_floor3, procedural-1..3,procedural-2") == (
        "thesis_floor3",
        "procedural-1",
        "procedural-2",
        "procedural-3",
    )
    assert parse_worlds("procedural-2..3-floor2") == ("procedural-2-floor2", "procedural-3-floor2")
    with pytest.raises(HdlocError, match="empty"):
        parse_worlds("procedural-5..2")
    assert parse_days("all") == ("sunny", "cloudy", "overcast", "evening")
    with pytest.raises(HdlocError, match="unknown day 'rainy'"):
        parse_days("sunny,rainy")
    c = SweepConfig(worlds=("a", "b"), train_days=("sunny", "cloudy"), test_days=("cloudy",), seeds=3)
    cells = c.cells()
    assert len(cells) == 2 * 2 * 1 * 3 and len(set(cells)) == len(cells)
    assert cells[0] == Cell("a", "sunny", "cloudy", 0) and cells[-1] == Cell("b", "cloudy", "cloudy", 2)
    with pytest.raises(HdlocError, match="unknown method 'sift'"):
        SweepConfig(methods=("places", "sift"))
    with pytest.raises(HdlocError, match="seeds"):
        SweepConfig(seeds=0)


def test_tour_specs_are_shared_and_keyed():
    c = SweepConfig(worlds=("procedural-1",), train_days=("sunny", "cloudy"), test_days=("cloudy",), frames=30)
    a = tour_specs(c, Cell("procedural-1", "sunny", "cloudy", 0))
    b = tour_specs(c, Cell("procedural-1", "cloudy", "cloudy", 0))
    assert a[1] == b[1]  # the same test tour serves both training days
    assert a[0].seed != a[1].seed  # a cell's two tours never share their wobble
    same_day = tour_specs(c, Cell("procedural-1", "cloudy", "cloudy", 0))
    assert same_day[0].day == same_day[1].day and same_day[0].seed != same_day[1].seed
    from hdloc.studies.sweep import tour_path

    assert tour_path(a[0], "t") == tour_path(tour_specs(c, Cell("procedural-1", "sunny", "cloudy", 0))[0], "t")
    assert tour_path(a[0], "t") != tour_path(a[1], "t")
    wider = SweepConfig(worlds=("procedural-1",), frames=30, width=400)
    assert tour_path(tour_specs(wider, Cell("procedural-1", "sunny", "cloudy", 0))[0], "t") != tour_path(a[0], "t")
    assert cell_file(c, Cell("procedural-1", "sunny", "cloudy", 0)) != cell_file(
        wider, Cell("procedural-1", "sunny", "cloudy", 0)
    )


def test_conditions_change_the_test_tour_only():
    """--conditions: each is a cell of its own (the plain cell keeps its old name), changing the test
    tour's spec and never the training tour's; '+' composes them, clashes and unknown names are refused."""
    from hdloc.studies.sweep import parse_conditions

    assert parse_conditions("plain, night,lane+reverse") == ("plain", "night", "lane+reverse")
    c = SweepConfig(worlds=("procedural-1",), frames=30, conditions=("plain", "night+reverse", "rig-low"))
    cells = c.cells()
    assert [x.condition for x in cells] == ["plain", "night+reverse", "rig-low"]
    assert cells[0].name == "procedural-1__sunny__cloudy__s0" and cells[1].name.endswith("__night+reverse")
    plain, night, low = (tour_specs(c, x) for x in cells)
    assert plain[0] == night[0] == low[0]  # one training tour for every condition
    assert (night[1].day, night[1].camera, night[1].reverse) == ("night", "night", True)
    assert low[1].rig == "low" and low[1].day == "cloudy" and plain[1].rig == "default"
    assert cell_file(c, cells[0]) != cell_file(c, cells[1])
    refused = (("fog", "unknown condition 'fog'"), ("lane+lane-right", "sets lane twice"), ("", "no condition"))
    for bad, match in refused:
        with pytest.raises(HdlocError, match=match):
            parse_conditions(bad)


def _row(world, a, b, seed, acc, status="ok"):
    r = {"world": world, "train_day": a, "test_day": b, "seed": seed, "status": status, "error": ""}
    if status == "ok":
        r |= {"places_accuracy": acc, "places_macro": acc, "places_ms_per_frame": 2.0, "places_fit_s": 1.0}
        r |= {"places_s": 1.5, "render_s": 3.0, "cell_s": 5.0 + acc}
    else:
        r["error"] = "ValueError: broken"
    return r


def test_results_files(tmp_path):
    c = SweepConfig(worlds=("w1", "w2"), train_days=("sunny", "cloudy"), test_days=("cloudy",), methods=("places",))
    rows = [
        _row("w1", "sunny", "cloudy", 0, 0.5),
        _row("w1", "cloudy", "cloudy", 0, 1.0),
        _row("w2", "sunny", "cloudy", 0, 0.25),
        _row("w2", "cloudy", "cloudy", 0, 0.0, status="failed"),
    ]
    s = write_results(tmp_path, c, rows, 4, {"wall_s": 30.0, "cells_run": 4})
    with open(tmp_path / "results.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["world"] for r in table] == ["w1", "w1", "w2", "w2"]
    assert table[0]["places_accuracy"] == "0.5" and table[3]["status"] == "failed" and table[3]["places_accuracy"] == ""
    m = s["methods"]["places"]
    assert m["cells"]["n"] == 3 and m["cells"]["mean"] == pytest.approx(np.mean([0.5, 1.0, 0.25]))
    assert m["per_building"] == {"w1": 0.75, "w2": 0.25}
    assert m["day_by_day"] == {"sunny": {"cloudy": pytest.approx(0.375)}, "cloudy": {"cloudy": 1.0}}
    assert s["finished"] == 3 and len(s["failed"]) == 1 and "broken" in s["failed"][0]["error"]
    assert s["this_run"]["cells_per_minute"] == pytest.approx(8.0)
    assert json.loads((tmp_path / "summary.json").read_text())["methods"]["places"]["per_building"]["w2"] == 0.25
    report = (tmp_path / "report.md").read_text()
    assert "| places | 58.3 %" in report and "Failed cells" in report and "w2 cloudy→cloudy seed 0" in report
    pytest.importorskip("matplotlib")
    assert (tmp_path / "figures" / "accuracy_by_building.png").stat().st_size > 1000
    assert (tmp_path / "figures" / "day_by_day.png").stat().st_size > 1000
    assert summarise(c, [], 4, {})["missing"] == 4


def _sweep_args(out, *extra):
    base = ["sweep", "--worlds", "procedural-1", "--frames", "30", "--width", "96", "--height", "64"]
    return [*base, "--out", str(out), *extra]


def test_bad_input_loses_nothing(tmp_path, capsys, monkeypatch):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    assert main(_sweep_args(busy)) == 2
    assert "not empty" in capsys.readouterr().err
    assert main(_sweep_args(busy, "--force")) == 2
    assert "did not write" in capsys.readouterr().err and (busy / "notes.txt").read_text() == "mine"
    assert main(_sweep_args(tmp_path / "o", "--frames", "100000")) == 2
    err = capsys.readouterr().err
    assert "route of procedural-1 has only" in err and not (tmp_path / "o").exists()
    assert main(_sweep_args(tmp_path / "o", "--worlds", "nowhere")) == 2
    assert "unknown world 'nowhere'" in capsys.readouterr().err
    assert main(_sweep_args(tmp_path / "o", "--methods", "places,magic")) == 2
    assert "unknown method 'magic'" in capsys.readouterr().err
    if importlib.util.find_spec("ray") is not None:
        assert main(_sweep_args(tmp_path / "o", "--address", "127.0.0.1:1")) == 2  # no cluster there
        assert "nothing answers at 127.0.0.1:1" in capsys.readouterr().err and not (tmp_path / "o").exists()
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    assert main(_sweep_args(tmp_path / "o")) == 2
    assert "hdloc[scale]" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_sweep_force_keeps_look_alike_files_through_the_command(tmp_path):
    """#41's second data loss, through ``python -m hdloc sweep`` in a subprocess: ``--force`` on a sweep's
    folder whose list names ``results.csv`` is refused, before any work, while ``results.csv.bak`` and
    ``figures/old_copy/`` (the user's, named like hdloc's) are there; everything is kept."""
    out = tmp_path / "sweep"
    (out / "figures" / "old_copy").mkdir(parents=True)
    (out / ".hdloc-outputs.json").write_text(json.dumps({"format": "hdloc-outputs", "files": ["results.csv"]}))
    (out / "results.csv").write_text("hdloc's")
    (out / "results.csv.bak").write_text("mine")
    (out / "figures" / "old_copy" / "a.png").write_bytes(b"mine")
    proc = subprocess.run(
        [sys.executable, "-m", "hdloc", *_sweep_args(out, "--force")], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 2 and "did not write" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert (out / "results.csv.bak").read_text() == "mine" and (out / "figures" / "old_copy" / "a.png").exists()
    assert (out / "results.csv").read_text() == "hdloc's"  # refused before anything was cleared


@pytest.mark.slow  # about a minute: the default suite stays under ten
def test_sweep_on_local_ray(tmp_path):
    """Two cells on Ray: rows equal to the same cells run here, one by one; a second run runs nothing."""
    pytest.importorskip("ray")
    c = SweepConfig(
        worlds=("procedural-1",), test_days=("cloudy", "sunny"), frames=40, width=96, height=64, out=str(tmp_path / "s")
    )
    rows = run_sweep(c, progress=False)
    assert [r["status"] for r in rows] == ["ok", "ok"], rows
    assert all(r["pid"] != os.getpid() for r in rows)  # run by Ray's workers
    solo = SweepConfig(**(c.to_dict() | {"out": str(tmp_path / "solo")}))
    for cell, row in zip(c.cells(), rows):
        assert _results(run_cell(solo, cell)) == _results(row)
    again = run_sweep(c, progress=False)
    assert [r["run_id"] for r in again] == [r["run_id"] for r in rows]  # finished cells do not run again
    assert len((tmp_path / "s" / "attempts.log").read_text().splitlines()) == 2
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["this_run"]["cells_run"] == 0


@pytest.mark.slow
def test_a_failing_cell_is_retried_once_then_recorded(tmp_path):
    """A cell whose cached test tour is broken fails, runs once more, is recorded with its error; the other runs."""
    pytest.importorskip("ray")
    from hdloc.studies.sweep import tour_path

    c = SweepConfig(
        worlds=("procedural-2",),
        test_days=("cloudy", "sunny"),
        frames=30,
        width=96,
        height=64,
        out=str(tmp_path / "s"),
        tours=str(tmp_path / "cache"),  # a tour cache of its own, outside the results
    )
    broken = tour_path(tour_specs(c, c.cells()[1])[1], c.tours_dir)
    broken.mkdir(parents=True)  # "in the cache", but not a tour
    rows = run_sweep(c, progress=False)
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert "has no meta.json" in rows[1]["error"]
    attempts = [line.split()[0] for line in (tmp_path / "s" / "attempts.log").read_text().splitlines()]
    assert attempts.count(cell_file(c, c.cells()[1]).stem) == 2  # retried once
    assert attempts.count(cell_file(c, c.cells()[0]).stem) == 1
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["finished"] == 1 and "has no meta.json" in summary["failed"][0]["error"]
    assert "Failed cells" in (tmp_path / "s" / "report.md").read_text()


@pytest.mark.slow
def test_sweep_interrupted_and_resumed(tmp_path):
    """2 procedural buildings x 2 days: interrupted with Ctrl-C, started again; every cell ran
    once, and the rows equal the cells run one by one."""
    pytest.importorskip("ray")
    out = tmp_path / "sweep"
    args = ["--worlds", "procedural-1..2", "--train-days", "sunny,cloudy", "--test-days", "sunny,cloudy"]
    args += ["--frames", "100", "--width", "96", "--height", "64", "--out", str(out)]
    env = os.environ | {"PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "hdloc", "sweep", *args], env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 600
    while time.time() < deadline and proc.poll() is None:
        if len(list((out / "cells").glob("*.json"))) >= 2:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "run the same command again" in err
    first = {p.name: json.loads(p.read_text()) for p in (out / "cells").glob("*.json")}
    assert 2 <= len(first) < 8, "the interrupt came too late to leave work undone"

    assert main(["sweep", *args]) == 0  # resumed
    config = SweepConfig(
        worlds=("procedural-1", "procedural-2"),
        train_days=("sunny", "cloudy"),
        test_days=("sunny", "cloudy"),
        frames=100,
        width=96,
        height=64,
        out=str(out),
    )
    rows = {p.name: json.loads(p.read_text()) for p in (out / "cells").glob("*.json")}
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows.values())
    for name, row in first.items():
        assert rows[name]["run_id"] == row["run_id"]  # finished before the interrupt: kept, not run again
    attempts = [line.split()[0] for line in (out / "attempts.log").read_text().splitlines()]
    for name in first:
        assert attempts.count(name.removesuffix(".json")) == 1
    with open(out / "results.csv") as f:
        assert len(list(csv.DictReader(f))) == 8
    solo = SweepConfig(**(config.to_dict() | {"out": str(tmp_path / "solo")}))
    for cell in config.cells():
        row = rows[cell_file(config, cell).name]
        assert _results(run_cell(solo, cell)) == _results(row), cell
    assert sum(r["labels"] > 1 for r in rows.values()) >= 4  # the tours cross hallways: accuracy means something


def test_checking_many_worlds_shows_its_progress(capsys):
    """#41: ``--worlds procedural-1..100000`` printed nothing while every world was checked."""
    from hdloc.studies.sweep.cells import SweepConfig, parse_worlds
    from hdloc.studies.sweep.runner import _check_tours

    config = SweepConfig(worlds=parse_worlds("procedural-1..25"), train_days=("sunny",), test_days=("cloudy",))
    _check_tours(config, config.cells(), progress=True)
    assert "checking the worlds" in capsys.readouterr().err
    _check_tours(config, config.cells()[:3], progress=True)  # a few: no bar
    assert "checking the worlds" not in capsys.readouterr().err
