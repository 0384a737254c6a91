"""The thesis's own system on the world built to be its building, one cause at a time.

    python benchmarks/bench_thesis.py [--size 360x240] [--world thesis_floor3] [--frames N]
        [--cameras ideal wb exposure noise jpeg robot] [--settings literal components thesis]
        [--ablations] [--orders] [--errors] [--materials] [--real] [--json out.json]

The main job's four training days and its held-out day (``hdloc.studies.experiment``) are rendered once through
the ideal camera (kept in ``--cache``); each camera effect of the robot camera is then applied alone
(``wb``: white-balance drift ±6 %, ``exposure``: auto exposure, ``noise``: sensor noise of 3 levels,
``jpeg``: quality 80) and all together (``robot``), exactly as a tour applies them. For each camera and
each setting of ``hdloc.LocationConfig.for_tour(..., percepts=...)`` the model is trained on the first
tour and updated with the other three (Costello (2011), Table 4-3), and the row gives:

- ``P``: percepts; ``kept``: the share of patch vectors thinning kept (the thesis: about a third);
- ``pure``: the share of patches whose percept's majority material is their own; ``own``: of the
  materials behind at least 2 % of the patches, those that are the majority of a percept of purity
  ≥ 75 % (the renderer's material of every patch of every third frame, ``sim_worlds.tours.masks.material_grid``);
- ``J``: regions; ``hall``: hallway changes with a border within ±10 frames; ``prec``: the share of
  borders within ±10 frames of a hallway or stretch change (the thesis's borders: turns and the end of
  a skylit stretch);
- ``thesis 1/3/4``: the thesis's scoring after 1, 3 and 4 tours — a test frame is right when its
  recognised region is the discovered region of the nearest training pose
  (``hdloc.evaluation.metrics.thesis_protocol``); ``chance``: always the most frequent area;
- ``hallway 1/3/4``: regions mapped to hallways by majority on the first tour, scored on true hallways;
- ``worst``: the worst area under the thesis's scoring after 4 tours; ``train s``: training time.

``--ablations`` adds rows of the default with one of its readings changed back (colour constancy off,
the blur off, the printed divisor 20, the printed merge distance 1.0, connected-components merging,
eq. 4.5 as a plain sum over the percepts present, borders 5 frames before the curve's peaks, a later
tour's local means averaged half and half with the current ones).

``--errors`` prints under each row where its one-tour errors lie: within 10 frames of a border, or
20 or more from any.

``--materials`` prints under each row the materials' own means taken as the percepts (supervised by the
renderer's material grid): the purity and ``own`` any colour percepts could reach, and where each material
without a percept of its own goes.

``--orders`` adds the default trained on each training day in turn, updated with the others in order.

``--real`` adds Gardens Point day_left → day_right (the repository's ``shared/realdata``): trained on
day_left, a day_right frame is right when its region is that of the day_left frame with its index;
with where its errors lie, as ``--errors`` prints them, and (``day_left``) the accuracy on the training
frames themselves, whose truth is their own region.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hdloc  # noqa: E402
from hdloc.evaluation import metrics as ev  # noqa: E402
from hdloc.studies.experiment import TEST_DAY, TRAIN_DAYS  # noqa: E402

SETTINGS = ("literal", "components", "thesis")
CAMERAS = ("ideal", "wb", "exposure", "noise", "jpeg", "robot")
TOLERANCE = 10  # frames, as in the main job


def _without(part: str, **changes):
    return lambda c: dataclasses.replace(c, **{part: dataclasses.replace(getattr(c, part), **changes)})


#: one reading of the default (``percepts="thesis"``) changed at a time, through the public config fields
ABLATIONS = {
    "no constancy": _without("features", white_balance=None, blur=0.0),
    "no blur": _without("features", blur=0.0),
    "divisor 20": _without("percepts", thin_share=None),
    "distance 1": _without("percepts", merge_percepts=None),
    "merge components": _without("percepts", merge="components"),
    "sum of A": _without("recognition", normalize_by_present=False),
    "shift -5": _without("regions", border_shift=-5),
    "update halves": _without("recognition", update_average="halves"),
}


def camera_models() -> dict:
    from sim_worlds.render.camera import CAMERAS as NAMED
    from sim_worlds.render.camera import CameraModel

    robot = NAMED["robot"]
    return {
        "ideal": NAMED["ideal"],
        "wb": CameraModel(white_balance=robot.white_balance),
        "exposure": CameraModel(exposure=True),
        "noise": CameraModel(noise=robot.noise),
        "jpeg": CameraModel(jpeg=robot.jpeg),
        "robot": robot,
    }


def through(camera, tour) -> list[np.ndarray]:
    from sim_worlds.render.camera import Camera

    c = Camera(camera, tour.seed)
    return [c.apply(f, i) for i, f in enumerate(tour.frames)]


def _labels(means, features, grids) -> tuple[np.ndarray, np.ndarray]:
    """Every patch with a material, labelled by its nearest of ``means`` (as the thesis labels patches),
    and its material."""
    clf = hdloc.percepts.NearestMeanClassifier(np.ascontiguousarray(means, np.float32))
    labs = np.concatenate([clf.dots(f)[0] for f in features])
    mats = np.concatenate([g.ravel() for g in grids])
    ok = mats >= 0
    return labs[ok], mats[ok]


def _purity(labs, mats, n_labels: int) -> tuple[np.ndarray, float, set, set]:
    """(percept × material table, purity, materials that are the majority of a percept of purity ≥ 75 %,
    materials behind ≥ 2 % of the patches)."""
    table = np.zeros((n_labels, mats.max() + 1), np.int64)
    np.add.at(table, (labs, mats), 1)
    n = max(labs.size, 1)
    size = table.sum(axis=1)
    own = {int(table[k].argmax()) for k in range(n_labels) if size[k] and table[k].max() >= 0.75 * size[k]}
    return table, float(table.max(axis=1).sum() / n), own, set(np.flatnonzero(table.sum(axis=0) / n >= 0.02).tolist())


def material_scores(model, features, grids) -> tuple[float, int, int]:
    """(purity, materials with a percept of their own, materials behind >= 2 % of the patches)."""
    _, pure, own, common = _purity(*_labels(model.percepts_, features, grids), model.n_percepts)
    return pure, len(common & own), len(common)


def material_oracle(features, grids, names=None) -> dict:
    """Percepts that are the materials themselves: each material's normalised mean patch (supervised by
    the renderer's material grid), every patch labelled by the nearest. The same purity and ``own`` as
    :func:`material_scores`: what any colour percepts of these features could reach at best, and, per
    material behind >= 2 % of the patches without one, where its patches go or who shares its mean."""
    import scipy.sparse as sp

    from hdloc.percepts.learning import stack_features

    ip, ix, vv = stack_features(features)
    mats = np.concatenate([g.ravel() for g in grids])
    kinds = np.unique(mats[mats >= 0])
    k_of = np.full(mats.max() + 1, -1, np.int64)
    k_of[kinds] = np.arange(kinds.size)
    ok = np.flatnonzero(mats >= 0)
    onehot = sp.csr_matrix((np.ones(ok.size), (k_of[mats[ok]], ok)), shape=(kinds.size, mats.size))
    means = np.asarray((onehot @ sp.csr_matrix((vv, ix, ip), shape=(mats.size, features[0].n_features))).todense())
    means /= np.linalg.norm(means, axis=1, keepdims=True)
    labs, m = _labels(means, features, grids)
    table, pure, own, common = _purity(labs, m, kinds.size)  # rows: the materials' means, by kinds' order
    size = table.sum(axis=1)

    def name(mat):
        return names[mat] if names and mat < len(names) else str(mat)

    def why(mat):  # where a material without a percept of its own goes, or who shares its own mean
        k = int(k_of[mat])
        if table[:, mat].argmax() != k:
            return f"goes to {name(int(kinds[table[:, mat].argmax()]))}"
        other = table[k].copy()
        other[mat] = -1
        return f"{100 * table[k, mat] / size[k]:.0f}% pure, shared with {name(int(other.argmax()))}"

    return {
        "purity": pure,
        "own": len(common & own),
        "materials": len(common),
        "lost": {name(mat): why(mat) for mat in sorted(common - own)},
        "purity_by_material": {name(mat): float(table[k_of[mat], mat] / max(size[k_of[mat]], 1)) for mat in common},
    }


def _materials(model, frames, train0, oracle: bool):
    """:func:`material_scores` of the first tour's frames that carry a material grid (every third),
    and with ``oracle`` :func:`material_oracle` too (else None); the frames' features extracted once."""
    if train0.materials is None or not len(train0.materials):  # rendered with the first tour only
        return float("nan"), 0, 0, None
    ext = hdloc.features.FeatureExtractor(model.config.features)
    features = [ext.extract(f) for f in frames[::3]]
    grids = list(train0.materials)[: len(features)]
    pure, own, common = material_scores(model, features, grids)
    return pure, own, common, (material_oracle(features, grids, train0.material_names) if oracle else None)


def run_row(setting: str, frames: list, tours: list, size, oracle: bool = False) -> dict:
    train0, test = tours[0], tours[-1]
    if setting in ABLATIONS:  # the default with one reading changed
        cfg = ABLATIONS[setting](hdloc.LocationConfig.for_tour(len(frames[0]), *size))
    else:
        cfg = hdloc.LocationConfig.for_tour(len(frames[0]), *size, percepts=setting)
    t = time.perf_counter()
    model = hdloc.train_location_model(frames[0], cfg, seed=0)
    train_s = time.perf_counter() - t
    pure, own, common, by_oracle = _materials(model, frames[0], train0, oracle)
    true_h = ev.true_transitions(train0.hallway)
    true_s = ev.true_transitions(train0.stretch)
    hall = ev.border_scores(model.borders_, true_h, TOLERANCE)
    anyb = ev.border_scores(model.borders_, true_s, TOLERANCE)  # stretch changes include the hallway changes
    train_xy = np.stack([train0.x, train0.y], 1)
    test_xy = np.stack([test.x, test.y], 1)
    mapping = ev.map_regions(model.frame_region_, train0.hallway)
    regions0 = model.frame_region_.copy()
    nearest = np.argmin(
        ((test_xy[:, None] - train_xy[None]) ** 2).sum(-1), axis=1
    )  # the training pose of each test frame

    first_pred = []

    def score():
        pred = [model.recognize(f).region for f in frames[-1]]
        first_pred[:] = first_pred or pred
        proto = ev.thesis_protocol(pred, train_xy, regions0, test_xy)
        hallway = ev.accuracy_table([mapping[p] for p in pred], list(test.hallway))
        return proto, hallway

    out = {"setting": setting, "percepts": model.n_percepts, "kept": model.info_.n_database / model.info_.n_vectors}
    out |= {"purity": pure, "own": own, "materials": common, "regions": model.n_regions}
    out |= {"hallway_borders": hall["matched"], "hallway_changes": hall["true"], "border_precision": anyb["precision"]}
    out["train_s"] = train_s
    if by_oracle is not None:
        out["material_oracle"] = by_oracle
    scores = {1: score()}
    for k in (1, 2):
        model.update(frames[k])
    scores[3] = score()
    model.update(frames[3])
    scores[4] = score()
    out["thesis"] = {n: s[0]["overall"] for n, s in scores.items()}
    out["hallway"] = {n: s[1]["overall"] for n, s in scores.items()}
    out["chance"] = scores[1][0]["chance"]
    out["worst_area"] = min(v["accuracy"] for v in scores[4][0]["per_label"].values())
    out["per_area"] = {n: {str(a): v["accuracy"] for a, v in s[0]["per_label"].items()} for n, s in scores.items()}
    wrong = np.array([model_pred != t for model_pred, t in zip(first_pred, regions0[nearest])])
    out["near_borders"] = near_borders(wrong, nearest, model.borders_)
    return out


HEADER = (
    f"{'camera':<9} {'setting':<16} {'P':>3} {'kept':>6} {'pure':>5} {'own':>5} {'J':>3} {'hall':>5} {'prec':>5} "
    f"{'thesis 1/3/4':>17} {'chance':>6} {'hallway 1/3/4':>17} {'worst':>5} {'train s':>7}"
)


def fmt(camera: str, r: dict) -> str:
    pct = lambda d: "/".join(f"{100 * d.get(k, d.get(str(k))):.1f}" for k in (1, 3, 4))  # noqa: E731 (JSON: str keys)
    return (
        f"{camera:<9} {r['setting']:<16} {r['percepts']:>3} {100 * r['kept']:>5.1f}% {100 * r['purity']:>4.0f}% "
        f"{r['own']:>2}/{r['materials']:<2} {r['regions']:>3} {r['hallway_borders']:>2}/{r['hallway_changes']:<2} "
        f"{r['border_precision']:>5.2f} {pct(r['thesis']):>17} {100 * r['chance']:>5.1f}% {pct(r['hallway']):>17} "
        f"{100 * r['worst_area']:>4.0f}% {r['train_s']:>7.1f}"
    )


def print_under(r: dict, errors: bool) -> None:
    """The lines under a row: the materials' own means as percepts (``--materials``) and where its
    one-tour errors lie (``--errors``)."""
    if "material_oracle" in r:
        mo = r["material_oracle"]
        lost = "; ".join(f"{k.removeprefix('mat_')} {v}" for k, v in mo["lost"].items())
        print(
            f"{'':<26} the materials' own means as percepts: {100 * mo['purity']:.0f}% pure, "
            f"{mo['own']}/{mo['materials']} own; lost: {lost or 'none'}",
            flush=True,
        )
    if errors:
        nb = r["near_borders"]
        print(
            f"{'':<26} one tour: {100 * nb['errors_within_10']:.0f} % of the errors on the "
            f"{100 * nb['frames_within_10']:.0f} % of frames within 10 of a border; "
            f"{100 * nb['accuracy_beyond_20']:.1f} % right 20 or more from any",
            flush=True,
        )


def near_borders(wrong: np.ndarray, at: np.ndarray, borders) -> dict:
    """Where errors lie (``wrong`` per test frame, ``at`` its training frame): the share of them within 10
    frames of a border, the share of frames there, and the accuracy 20 or more frames from any border."""
    to_border = np.min(np.abs(np.asarray(at)[:, None] - np.asarray(borders)[None]), axis=1, initial=10**9)
    return {
        "errors_within_10": float(wrong[to_border < 10].sum() / max(wrong.sum(), 1)),
        "frames_within_10": float(np.mean(to_border < 10)),
        "accuracy_beyond_20": float(1 - wrong[to_border >= 20].mean()) if (to_border >= 20).any() else float("nan"),
    }


def gardens_point(settings, width: int = 480) -> list[dict]:
    """Region accuracy day_left -> day_right: the truth of query frame i is the region of reference frame i."""
    from _common import GARDENS_POINT, load_gardens_point

    if not GARDENS_POINT.exists():
        print(f"\nGardens Point: {GARDENS_POINT} not found, skipped")
        return []

    ref, query = load_gardens_point("day_left", width), load_gardens_point("day_right", width)
    n = min(len(ref), len(query))
    h = ref[0].shape[0]
    print(f"\nGardens Point day_left -> day_right ({n} frames, {width}x{h}): region accuracy")
    print(f"  {'setting':<11} {'P':>3} {'J':>3} {'accuracy':>8} {'constant':>8} {'day_left':>8}")
    rows = []
    for s in settings:
        cfg = hdloc.LocationConfig.for_tour(n, width, h, percepts=s)
        model = hdloc.train_location_model(ref[:n], cfg, seed=0)
        pred = np.array([model.recognize(f).region for f in query[:n]])
        truth = model.frame_region_[:n]
        acc = float(np.mean(pred == truth))
        const = float(np.bincount(truth).max() / n)
        wrong = pred != truth
        near = near_borders(wrong, np.arange(n), model.borders_)
        own = float(np.mean([model.recognize(f).region == r for f, r in zip(ref[:n], truth)]))
        rows.append({"setting": s, "percepts": model.n_percepts, "regions": model.n_regions, "accuracy": acc})
        rows[-1] |= {"constant": const, "near_borders": near, "training_frames": own}
        print(
            f"  {s:<11} {model.n_percepts:>3} {model.n_regions:>3} {acc:>8.3f} {const:>8.3f} {own:>8.3f}   "
            f"{100 * near['errors_within_10']:.0f} % of the errors on the {100 * near['frames_within_10']:.0f} % of "
            f"frames within 10 of a border; {100 * near['accuracy_beyond_20']:.1f} % right 20 or more from any"
        )
    return rows


def first_tours(tours: list, models: dict, cameras, size) -> list[dict]:
    """The default setting trained on each training day in turn and updated with the others in their
    order: does the update's curve depend on how like the test day the first tour is?"""
    print(f"\nthe first tour ({', '.join(t.name for t in tours[:-1])}; test {tours[-1].name}):", flush=True)
    print(HEADER.replace("setting         ", "first tour      "), flush=True)
    rows = []
    for cam in cameras:
        frames = [through(models[cam], t) for t in tours]
        for first in range(len(tours) - 1):
            order = [first] + [k for k in range(len(tours) - 1) if k != first] + [len(tours) - 1]
            r = run_row("thesis", [frames[k] for k in order], [tours[k] for k in order], size)
            r["setting"] = tours[first].name
            rows.append({"camera": cam, "first_tour": tours[first].name} | r)
            print(fmt(cam, r), flush=True)
    return rows


def main() -> None:
    from _thesis_tours import load_tours

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", default="360x240")
    p.add_argument("--world", default="thesis_floor3")
    p.add_argument("--frames", type=int, default=None, help="frames per tour (default: the whole loop)")
    p.add_argument("--cameras", nargs="+", default=list(CAMERAS), choices=CAMERAS)
    p.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=hdloc.config.PERCEPT_SETTINGS)
    p.add_argument(
        "--ablations",
        action="store_true",
        help="rows of the default with one reading changed at a time: " + ", ".join(ABLATIONS),
    )
    p.add_argument("--cache", default="runs/bench_thesis_tours", help="where the rendered tours are kept")
    p.add_argument("--real", action="store_true", help="add Gardens Point day_left -> day_right")
    p.add_argument(
        "--orders",
        action="store_true",
        help="the default setting with each training day as the first tour (the others follow in order)",
    )
    p.add_argument(
        "--errors",
        action="store_true",
        help="under each row, where the one-tour errors lie: near a border (within 10 frames) or far (20 or more)",
    )
    p.add_argument(
        "--materials",
        action="store_true",
        help="under each row, the materials' own means as percepts: the purity any colour percepts could reach",
    )
    p.add_argument("--json", default=None, help="also write every figure to this file")
    a = p.parse_args()
    size = tuple(int(v) for v in a.size.split("x"))
    print(f"{a.world} {size[0]}x{size[1]}: rendering or reading the tours ...", flush=True)
    tours = load_tours(a.world, size, TRAIN_DAYS + (TEST_DAY,), Path(a.cache), a.frames)
    print(f"tours: {', '.join(f'{t.name} ({len(t.frames)})' for t in tours)}; test {tours[-1].name}\n")
    models = camera_models()
    print(HEADER, flush=True)
    rows = []
    for cam in a.cameras:
        frames = [through(models[cam], t) for t in tours]
        for s in list(a.settings) + (list(ABLATIONS) if a.ablations else []):
            try:
                r = run_row(s, frames, tours, size, oracle=a.materials)
            except hdloc.HdlocError as e:
                print(f"{cam:<9} {s:<16} fails: {e}", flush=True)
                rows.append({"camera": cam, "setting": s, "error": str(e)})
                continue
            rows.append({"camera": cam} | r)
            print(fmt(cam, r), flush=True)
            print_under(r, a.errors)
    if a.orders:
        rows += first_tours(tours, models, a.cameras, size)
    real = gardens_point(a.settings) if a.real else []
    if a.json:
        Path(a.json).write_text(json.dumps({"size": size, "world": a.world, "rows": rows, "gardens_point": real}))


if __name__ == "__main__":
    main()
