"""The hdloc commands, in-process, on small tours."""

import contextlib
import io
import json

import numpy as np
import pytest

from hdloc.cli import main


@pytest.fixture(scope="module")
def tours(tmp_path_factory):
    root = tmp_path_factory.mktemp("tours")
    for name, day, seed in (("a", "sunny", 1), ("b", "cloudy", 2)):
        assert (
            main(
                [
                    "tour",
                    "--frames",
                    "110",
                    "--width",
                    "96",
                    "--height",
                    "64",
                    "--day",
                    day,
                    "--seed",
                    str(seed),
                    "--route",
                    "partial",
                    "--out",
                    str(root / name),
                    "--no-progress",
                ]
            )
            == 0
        )
    return root


def test_train_evaluate_recognize(tours, tmp_path, capsys):
    model = tmp_path / "m.npz"
    assert main(["train", str(tours / "a"), "--out", str(model)]) == 0
    assert "percepts" in capsys.readouterr().out
    assert main(["train", str(tours / "a"), "--out", str(model)]) == 2  # exists, no --force
    assert "--force" in capsys.readouterr().err
    assert main(["evaluate", "--model", str(model), str(tours / "b"), "--report", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert "overall" in out and "H1" in out and "hdloc places" in out
    m = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert m["format"] == "hdloc-metrics" and 0 <= list(m["tours"].values())[0]["table"]["overall"] <= 1
    assert 0 <= list(m["tours"].values())[0]["places"]["table"]["overall"] <= 1
    assert main(["recognize", "--model", str(model), str(tours / "b"), "--out", str(tmp_path / "r.csv")]) == 0
    rows = (tmp_path / "r.csv").read_text().splitlines()
    assert rows[0].startswith("frame,region") and "place_region" in rows[0] and len(rows) == 111
    assert main(["recognize", "--model", str(model), str(tours / "b"), "--out", str(tmp_path / "r.csv")]) == 2
    assert "--force" in capsys.readouterr().err
    assert (
        main(["recognize", "--model", str(model), str(tours / "b"), "--out", str(tmp_path / "r.json"), "--force"]) == 0
    )
    assert len(json.loads((tmp_path / "r.json").read_text())["frames"]) == 110


def test_oracle_training(tours, tmp_path):
    model = tmp_path / "o.npz"
    assert main(["train", str(tours / "a"), str(tours / "b"), "--out", str(model), "--oracle-regions"]) == 0
    import hdloc

    m = hdloc.load_model(model)
    assert m.info_.region_names == ["H1", "H2"] and m.n_regions == 2
    # the setting: the thesis's method by default (colour constancy, eq. 4.5's mean), the printed constants on request
    assert m.config.features.white_balance == "grey_world" and m.config.recognition.normalize_by_present
    literal = tmp_path / "lit.npz"
    assert main(["train", str(tours / "a"), "--out", str(literal), "--percepts", "literal"]) == 0
    lit = hdloc.load_model(literal)
    assert lit.config.features.white_balance is None and not lit.config.recognition.normalize_by_present
    assert lit.config.percepts.merge == "neighbours" and lit.config.percepts.merge_percepts is None


def test_bad_inputs(tours, tmp_path, capsys):
    import cv2
    import numpy as np

    folder = tmp_path / "imgs"
    folder.mkdir()
    for i in range(30):
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.full((64, 96, 3), i * 5, np.uint8))
    model = tmp_path / "m.npz"
    assert main(["train", str(tours / "a"), "--out", str(model)]) == 0
    assert main(["evaluate", "--model", str(model), str(folder)]) == 2
    assert "no ground truth" in capsys.readouterr().err
    assert main(["evaluate", "--model", str(model), str(tmp_path / "missing")]) == 2
    assert "no tour" in capsys.readouterr().err
    small = tmp_path / "small"
    assert main(["tour", "--frames", "3", "--width", "64", "--height", "48", "--out", str(small), "--no-progress"]) == 0
    assert main(["evaluate", "--model", str(model), str(small)]) == 2
    assert "trained on 96x64" in capsys.readouterr().err
    assert main(["recognize", "--model", str(model), str(folder)]) == 0  # no truth needed


def test_experiment_small(tmp_path, capsys):
    import cv2

    out, real = tmp_path / "exp", tmp_path / "footage"
    real.mkdir()
    rng = np.random.default_rng(0)
    for i in range(5):  # "footage" of another size: scaled to the tour's width, its aspect kept
        cv2.imwrite(str(real / f"{i}.png"), rng.integers(0, 256, (90, 160, 3), dtype=np.uint8))
    # in this process (a spawned pool imports everything again; tests/test_slow.py runs the pool)
    args = ["experiment", "--frames", "60", "--width", "96", "--height", "64", "--workers", "1", "--out", str(out)]
    assert main([*args, "--real", str(real)]) == 0
    text = capsys.readouterr().out
    assert "Table 4-3" in text and "SeqSLAM" in text
    m = json.loads((out / "metrics.json").read_text())
    assert {"hdloc, 1 tour", "hdloc, 3 tours", "hdloc, 4 tours", "hdloc, oracle regions, 4 tours"} <= set(m["columns"])
    places = {f"hdloc places, {n}" for n in ("1 tour", "3 tours", "4 tours")}
    assert places | {"hdloc places, discovered regions, 4 tours"} <= set(m["columns"])
    best = m["best"]["hdloc"]
    assert all(
        m["columns"][f"{best}, 1 tour"]["overall"] >= m["columns"][f"{f}, 1 tour"]["overall"]
        for f in ("hdloc", "hdloc places")
    )
    assert "The best hdloc recogniser" in text and "thesis's method" in (out / "report.md").read_text()
    for name in ("report.md", "map_regions.png", "segmentations.png"):
        assert (out / name).exists()
    # the thesis's scoring: discovered areas located by pose, after 1 / 3 / 4 tours, beside chance
    tp = m["thesis_protocol"]
    assert set(tp) == {"1", "3", "4"} and "scored as the thesis scored it" in text
    assert 0 < m["model"]["thinning_kept"] <= 1 and "thinning kept" in text
    for v in tp.values():
        assert 0 <= v["overall"] <= 1 and 0 < v["chance"] <= 1
        assert sum(a["frames"] for a in v["per_area"].values()) == m["n_frames"]["test"]
    assert "The thesis's scoring" in (out / "report.md").read_text()
    # beside the footage: noise has far more bins and edges than a rendered corridor
    r = m["realism"]
    assert r["n_frames"] == [30, 5] and r["width"] == 96 and r["footage"] == str(real)
    assert 0 < r["ratio"]["distinct_bins_per_frame"] < 1 and 0 < r["ratio"]["edge_density"] < 1
    k = "nonzero_bins_per_patch"
    assert r["ratio"][k] == pytest.approx(r["frames"][k] / r["real"][k], abs=2e-3)
    assert 0 <= r["emd"]["value"] <= 1 and r["emd"]["saturation"] > 0
    sheet = cv2.imread(str(out / "realism_sheet.png"))
    assert sheet.shape == (2 * 32, 3 * 48, 3)  # two rows of three tiles, half the frame's size
    assert "Rendered frames beside real footage" in (out / "report.md").read_text()
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err


@pytest.fixture(scope="module")
def novelty_tours(tmp_path_factory):
    """Trained on H1 and the start of H2; a further drive into H3 (never seen) past an orange cone and
    a pale poster in H1 (a cone: a red chair is the colour of the fittings' doors, so not novel)."""
    root = tmp_path_factory.mktemp("novelty")
    size = ["--width", "240", "--height", "160", "--route", "partial", "--no-progress"]
    assert main(["tour", "--frames", "120", "--seed", "0", "--out", str(root / "train"), *size]) == 0
    assert (
        main(
            [
                "tour",
                "--frames",
                "300",
                "--seed",
                "7",
                "--object",
                "cone:12:0.3",
                "--object",
                "pale_poster:20:1.1",
                "--out",
                str(root / "test"),
                *size,
            ]
        )  # fmt: skip
        == 0
    )
    assert main(["train", str(root / "train"), "--out", str(root / "m.npz")]) == 0
    return root


def _cli(*args) -> int:
    """``hdloc`` with its arguments as paths or strings."""
    return main([str(x) for x in args])


@pytest.fixture(scope="module")
def novelty_run(novelty_tours, tmp_path_factory):
    """``hdloc novelty`` over the test tour, learning, with its report, taught model and monitor saved."""
    root, out = novelty_tours, tmp_path_factory.mktemp("novelty_run")
    rep, taught, saved = out / "rep", out / "taught.npz", out / "monitor"
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        rc = _cli("novelty", "--model", root / "m.npz", root / "test", "--report", rep, "--save-model", taught,
                  "--save-monitor", saved)  # fmt: skip
    assert rc == 0
    return dict(root=root, rep=rep, taught=taught, saved=saved, printed=printed.getvalue())


def test_novelty_finds_learns_and_reports(novelty_run):
    import hdloc

    root, rep = novelty_run["root"], novelty_run["rep"]
    out = novelty_run["printed"]
    assert "untrained stretches >= 25 m declared: 1/1" in out and "novel region" in out
    doc = json.loads((rep / "novelty.json").read_text())
    assert doc["format"] == "hdloc-novelty" and doc["learn"] and doc["lighting"]
    res = doc["tours"][str(root / "test")]
    truth = res["truth"]
    assert [s["hallway"] for s in truth["novel_stretches"]] == ["H3"]
    assert truth["declared"] == 1 and truth["false_events"] == 0
    # H3's orange lines no trained stretch: distinguishable (the judge's target), and reported as such
    assert truth["novel_stretches"][0]["kind"] == "distinguishable" and truth["distinguishable"]["declared"] == 1
    assert truth["lookalike"]["n_stretches"] == 0 and "look-alike untrained stretches" in out
    assert truth["objects_eligible"] == 1 and truth["objects_true"] >= 1 and truth["object_recall"] == 1.0  # the cone
    # the pale poster is a known hard case for colour features: reported apart, whether found or not
    assert [(h["object"], h["kind"]) for h in truth["hard_objects"]] == [(1, "pale_poster")]
    assert "pale_poster (object 1; a known hard case for colour features, not judged)" in out
    judged = truth["objects_confirmed"] - truth["objects_in_untrained_places"]  # the new hallway's walls are not judged
    assert judged >= 1 and truth["object_precision"] == pytest.approx(truth["objects_true"] / judged)
    assert res["learned_regions"] and res["learned_objects"] >= 1
    frames = json.loads((rep / "test.frames.json").read_text())
    assert len(frames) == 300 and {"region", "distance", "over", "objects"} <= set(frames[0])
    for pic in ("test_timeline.png", "test_objects.png"):
        assert (rep / pic).stat().st_size > 1000 and pic in (rep / "report.md").read_text()
    before, after = hdloc.load_model(root / "m.npz"), hdloc.load_model(novelty_run["taught"])
    assert after.n_regions == before.n_regions + len(res["learned_regions"])
    assert after.n_percepts == before.n_percepts + res["learned_objects"]


def test_novelty_without_learning_learns_nothing(novelty_run, tmp_path, capsys):
    root = novelty_run["root"]
    rep = tmp_path / "rep"
    assert _cli("novelty", "--model", root / "m.npz", root / "test", "--report", novelty_run["rep"]) == 2
    assert "--force" in capsys.readouterr().err  # the report directory is not overwritten without --force
    assert _cli("novelty", "--model", root / "m.npz", root / "test", "--no-learn", "--report", rep) == 0
    res = json.loads((rep / "novelty.json").read_text())["tours"][str(root / "test")]
    assert res["learned_regions"] == [] and res["learned_objects"] == 0 and res["truth"]["declared"] == 1
    assert main(["novelty", str(root / "test")]) == 2  # neither --model nor --monitor
    assert "either --model" in capsys.readouterr().err


def test_novelty_searches_by_an_index_unless_exact(novelty_run, tmp_path):
    """The monitor's default search is the inverted file; ``--exact`` builds one that searches exactly,
    and it finds the same novel region on the small tour."""
    import hdloc

    root = novelty_run["root"]
    assert hdloc.NoveltyMonitor.load(novelty_run["saved"]).config.index == hdloc.memory.IndexConfig()
    rep, saved = tmp_path / "rep", tmp_path / "exact"
    args = ("--no-learn", "--exact", "--report", rep, "--save-monitor", saved)
    assert _cli("novelty", "--model", root / "m.npz", root / "test", *args) == 0
    assert hdloc.NoveltyMonitor.load(saved).config.index is None
    res = json.loads((rep / "novelty.json").read_text())["tours"][str(root / "test")]
    assert res["truth"]["declared"] == 1


def test_a_saved_monitor_knows_what_it_learned(novelty_run, tmp_path, capsys):
    """The saved monitor knows H3 now: the same tour again declares no novel region over it."""
    root, rep = novelty_run["root"], tmp_path / "rep"
    assert _cli("novelty", "--monitor", novelty_run["saved"], root / "test", "--train-tour", root / "train",
                "--report", rep) == 0  # fmt: skip
    res = json.loads((rep / "novelty.json").read_text())["tours"][str(root / "test")]
    h3 = [s for s in res["truth"]["novel_stretches"] if s["hallway"] == "H3"]
    assert h3 and not h3[0]["declared"]
    assert res["recognition"]["per_label"]["H3"]["accuracy"] >= 0.9  # as the regions learned from H3 (measured 1.00)
    assert "recognised by the nearest remembered frames" in capsys.readouterr().out


def test_novelty_rejects_a_tour_of_another_size(novelty_tours, tours, capsys):
    assert main(["novelty", "--model", str(novelty_tours / "m.npz"), str(tours / "b")]) == 2
    assert "trained on 240x160" in capsys.readouterr().err


@pytest.mark.slow  # about a minute: the default suite stays under ten
def test_novelty_splits_the_region_a_sunny_tour_cuts(tmp_path, capsys):
    """Trained on a cloudy drive of H1 and the first half of H2, whose curve hides the border the
    sunlit stretch gives a sunny drive: ``--split`` cuts that region, names the piece by its hallway
    and the saved model keeps it; training on both tours with ``--split`` makes the same cut. On the
    plain world (``--no-details``), as ``tests/library/test_splits.py``: with the fittings, training on both
    tours cuts twice. The setting is ``--percepts components``: under the thesis's setting the front
    end's grey world takes the sunlight's colour away, the sunny tour's curve has no border the cloudy
    one lacks, and there is nothing to split (``benchmarks/bench_split.py``)."""
    import hdloc

    size = ["--frames", "200", "--width", "240", "--height", "160", "--route", "partial", "--no-progress"]
    size += ["--no-details"]
    cloudy, sunny, m = tmp_path / "cloudy", tmp_path / "sunny", tmp_path / "m.npz"
    assert _cli("tour", *size, "--day", "cloudy", "--seed", "0", "--out", cloudy) == 0
    assert _cli("tour", *size, "--day", "sunny", "--seed", "1", "--out", sunny) == 0
    assert _cli("train", cloudy, "--percepts", "components", "--out", m) == 0
    before = hdloc.load_model(m)
    rep, taught = tmp_path / "rep", tmp_path / "taught.npz"
    assert _cli("novelty", "--model", m, sunny, "--split", "--report", rep, "--save-model", taught) == 0
    assert "split region" in capsys.readouterr().out
    res = json.loads((rep / "novelty.json").read_text())["tours"][str(sunny)]
    (sp,) = res["splits"]
    lo, hi = sp["training_frames"]
    assert lo in before.region_starts.tolist() and all(lo < t < hi for t in sp["training_borders"])
    after = hdloc.load_model(taught)
    assert after.n_regions == before.n_regions + len(res["learned_regions"]) + len(sp["regions"]) - 1
    tr = after.training_regions(200)
    assert tr[sp["training_borders"][0]] == sp["regions"][1] and tr[lo] == sp["region"]
    assert after.info_.learned_hallways[str(sp["regions"][1])] == "H2"
    assert _cli("train", cloudy, sunny, "--split", "--percepts", "components", "--out", tmp_path / "m2.npz") == 0
    assert "split region" in capsys.readouterr().out
    both = hdloc.load_model(tmp_path / "m2.npz")
    assert both.n_regions == before.n_regions + 1 and both.info_.n_tours == 2
    assert both.training_regions(200)[sp["training_borders"][0]] == before.n_regions
    assert _cli("train", cloudy, sunny, "--split", "--oracle-regions", "--out", tmp_path / "m3.npz") == 2
    assert _cli("novelty", "--model", m, sunny, "--split", "--no-learn") == 2
    assert "--no-learn" in capsys.readouterr().err


def _snapshot(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_force_never_deletes_what_hdloc_did_not_write(tours, tmp_path, capsys):
    """The reliability issue's data loss: ``--force`` on a directory holding the inputs."""
    import shutil

    sb = tmp_path / "sb"
    shutil.copytree(tours / "a", sb / "tour")
    assert main(["train", str(sb / "tour"), "--out", str(sb / "model.npz")]) == 0
    before = _snapshot(sb)
    capsys.readouterr()
    # novelty failing on its inputs, evaluate and experiment with --force on sb: each refused, nothing lost
    assert main(["novelty", "--model", str(sb / "nope.npz"), str(sb / "tour"), "--report", str(sb), "--force"]) == 2
    assert main(["evaluate", "--model", str(sb / "model.npz"), str(sb / "tour"), "--report", str(sb), "--force"]) == 2
    err = capsys.readouterr().err
    assert "did not write" in err and err.count("\n") == 2
    assert main(["experiment", "--out", str(sb), "--force", "--world", "nope"]) == 2
    assert main(["experiment", "--out", str(sb / "model.npz"), "--force", "--no-baselines", "--frames", "40"]) == 2
    assert "is a file" in capsys.readouterr().err
    assert _snapshot(sb) == before
    # a report directory hdloc wrote is rewritten with --force, and only its own files go
    rep = tmp_path / "rep"
    args = ["evaluate", "--model", str(sb / "model.npz"), str(sb / "tour"), "--report", str(rep)]
    assert main(args) == 0
    assert main(args) == 2  # exists, no --force
    assert main(args + ["--force"]) == 0
    assert (rep / "metrics.json").exists()
    (rep / "mine.txt").write_text("keep me")
    assert main(args + ["--force"]) == 2
    assert (rep / "mine.txt").read_text() == "keep me" and (rep / "metrics.json").exists()


def test_experiment_details_reach_every_tour(tmp_path):
    """``hdloc experiment`` renders every tour with the building's fittings (``--details``, the
    default), and every tour without them with ``--no-details``."""
    from hdloc.cli import build_parser
    from hdloc.studies.experiment import ExperimentConfig, run_experiment

    a = build_parser().parse_args(["experiment", "--details", "--out", str(tmp_path / "e")])
    assert a.details is True and build_parser().parse_args(["experiment"]).details is True
    assert build_parser().parse_args(["experiment", "--no-details"]).details is False
    for details in (True, False):
        seen = []

        def render(jobs, workers, seen=seen):
            seen.extend(spec for spec, _ in jobs)
            raise KeyboardInterrupt  # stop before any rendering

        with pytest.raises(KeyboardInterrupt):
            run_experiment(
                ExperimentConfig(out=str(tmp_path / f"e{details}"), frames=10, details=details), render=render
            )
        assert len(seen) == 5 and all(s.details is details for s in seen)
    assert ExperimentConfig().details is True


def test_experiment_condition_changes_the_held_out_tour_only(tmp_path, capsys):
    """--condition: the held-out tour under it (its folder named for it), the training tours as they
    were; an unknown condition is a one-line error before anything is written."""
    from hdloc.studies.experiment import ExperimentConfig, tour_jobs

    plain = tour_jobs(ExperimentConfig(quick=True))
    night = tour_jobs(ExperimentConfig(quick=True, condition="night+reverse"))
    assert [s for s, _ in plain[:4]] == [s for s, _ in night[:4]]
    spec, folder = night[4]
    assert (spec.day, spec.camera, spec.reverse, spec.seed) == ("night", "night", True, plain[4][0].seed)
    assert folder.name == "test_cloudy_night+reverse" and plain[4][1].name == "test_cloudy"
    out = tmp_path / "exp"
    assert main(["experiment", "--quick", "--condition", "fog", "--out", str(out)]) == 2
    assert "unknown condition 'fog'" in capsys.readouterr().err and not out.exists()
