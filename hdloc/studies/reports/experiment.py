"""The main job's tables and report: Table 4-3 with the best hdloc recogniser first, the verdict,
the terminal print-out, and ``report.md`` with its pictures."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def collapse(ts: list[int], gap: int) -> list[int]:
    """Merge transitions closer than ``gap`` frames (a label flickering at a corner) into the first."""
    out: list[int] = []
    for t in ts:
        if not out or t - out[-1] > gap:
            out.append(t)
    return out


THESIS = ("hdloc, 1 tour", "hdloc, 3 tours", "hdloc, 4 tours")  # the thesis's exact method


def best_columns(m: dict) -> dict:
    """The best hdloc recogniser (by its 1-tour overall accuracy, then 4 tours; families of
    columns named "<family>, N tour(s)") and the best baseline, by overall accuracy."""
    cols = m["columns"]
    families: dict = {}
    for c in cols:
        if c.startswith("hdloc") and "oracle" not in c and c.rsplit(", ", 1)[-1] in ("1 tour", "3 tours", "4 tours"):
            families.setdefault(c.rsplit(", ", 1)[0], []).append(c)
    full = {f: v for f, v in families.items() if len(v) == 3}
    best = max(full, key=lambda f: (cols[f"{f}, 1 tour"]["overall"], cols[f"{f}, 4 tours"]["overall"]))
    base = max((c for c in cols if not c.startswith("hdloc")), key=lambda c: cols[c]["overall"], default=None)
    return {"hdloc": best, "hdloc_columns": full[best], "baseline": base}


def table_4_3(m: dict) -> tuple[list[str], list[tuple[str, list[float]]]]:
    """Table 4-3: per label, the best hdloc recogniser after 1 / 3 / 4 tours, the thesis's exact
    method after 1 / 3 / 4 tours, and the best baseline. Returns (column names, rows of
    (label, accuracies in %)), the last two rows overall and macro average."""
    b = best_columns(m)
    names = list(b["hdloc_columns"]) + ([c for c in THESIS if c not in b["hdloc_columns"]])
    names += [b["baseline"]] if b["baseline"] else []
    cols = m["columns"]
    labels = list(cols[names[0]]["per_label"])
    rows = [(lab, [100 * cols[c]["per_label"].get(lab, {"accuracy": 0})["accuracy"] for c in names]) for lab in labels]
    rows.append(("overall", [100 * cols[c]["overall"] for c in names]))
    rows.append(("macro", [100 * cols[c]["macro"] for c in names]))
    return names, rows


def verdict(m: dict) -> str:
    """Which wins, in one sentence."""
    b = best_columns(m)
    cols = m["columns"]
    hd = cols[f"{b['hdloc']}, 1 tour"]["overall"]
    hd4 = cols[f"{b['hdloc']}, 4 tours"]["overall"]
    th = cols["hdloc, 1 tour"]["overall"]
    text = (
        f"The best hdloc recogniser, **{b['hdloc']}**, scores {100 * hd:.1f}% after one tour and "
        f"{100 * hd4:.1f}% after four (the thesis's method: {100 * th:.1f}%)"
    )
    if b["baseline"] is None:
        return text + "."
    bo = cols[b["baseline"]]["overall"]
    best_hd = max(hd, hd4)
    if round(100 * bo, 1) == round(100 * best_hd, 1):
        who = "**hdloc is level with the best baseline.**"
    else:
        who = "**the baseline beats hdloc here.**" if bo > best_hd else "**hdloc beats the best baseline.**"
    return (
        text + f"; the best baseline, **{b['baseline']}** (trained on all four labelled tours), {100 * bo:.1f}%: {who}"
    )


def print_experiment(m: dict) -> None:
    names, rows = table_4_3(m)
    print(
        f"\nTable 4-3 ({m['world']}, {m['resolution'][0]}x{m['resolution'][1]}; trained on "
        f"{', '.join(m['train_tours'])}; tested on {m['test_tour']})"
    )
    for k, c in enumerate(names):
        print(f"  [{k + 1}] {c}")
    print(f"{m['by']:<14}" + "".join(f"{f'[{k + 1}]':>9}" for k in range(len(names))))
    for lab, vals in rows:
        print(f"{lab:<14}" + "".join(f"{v:>8.1f}%" for v in vals))
    print(f"\n{'method':<48} {'overall':>8} {'macro':>8} {'ms/frame':>9}")
    for c, v in m["columns"].items():
        print(f"{c:<48} {100 * v['overall']:>7.1f}% {100 * v['macro']:>7.1f}% {v['ms_per_frame']:>9.2f}")
    if "thesis_protocol" in m:
        mo = m["model"]
        if "thinning_kept" in mo:
            md = mo.get("merge_distance")
            print(
                f"\nthe thesis's model: {mo['percepts']} percepts (the thesis: 16-19), thinning kept "
                f"{100 * mo['thinning_kept']:.1f}% of the patch vectors (the thesis: about a third)"
                + (f", means merged within {md:g}" if md is not None else "")
                + f", {mo['regions']} regions"
            )
        print("\n" + protocol_text(m))
    b = m["borders"]["hallway"]
    print(
        f"\nborders vs hallway changes (±{m['border_tolerance_frames']} frames): precision {b['precision']:.2f}, "
        f"recall {b['recall']:.2f} ({b['matched']}/{b['true']}); detected {b['detected']}"
    )
    print(verdict(m).replace("**", ""))


def protocol_table(m: dict) -> tuple[list[str], list[tuple[str, list[float]]]]:
    """The thesis's scoring (``metrics["thesis_protocol"]``): per discovered area, then overall, macro
    and chance, after 1 / 3 / 4 tours, in %."""
    tp = m["thesis_protocol"]
    names = [f"{n} tour{'s' if n != '1' else ''}" for n in tp]
    areas = sorted({a for v in tp.values() for a in v["per_area"]}, key=int)
    rows = []
    for a in areas:
        frames = tp["1"]["per_area"].get(a, {}).get("frames", 0)
        vals = [100 * v["per_area"].get(a, {"accuracy": 0.0})["accuracy"] for v in tp.values()]
        rows.append((f"area {a} ({frames} frames)", vals))
    for key in ("overall", "macro", "chance"):
        rows.append((key, [100 * v[key] for v in tp.values()]))
    return names, rows


def protocol_text(m: dict) -> str:
    names, rows = protocol_table(m)
    head = (
        "The thesis's method scored as the thesis scored it (Table 4-3: the truth of a test frame is the "
        "discovered area of the nearest training pose; the thesis: 48.6 / 81.6 / 83.3 %)"
    )
    lines = [head, f"{'':<24}" + "".join(f"{n:>10}" for n in names)]
    lines += [f"{lab:<24}" + "".join(f"{v:>9.1f}%" for v in vals) for lab, vals in rows]
    return "\n".join(lines)


def experiment_report(
    root: Path, m: dict, columns: dict, model, train0, test, true_h, true_s, world: str, by: str
) -> None:
    from . import plots as rp

    pics = []
    try:
        rp.plot_change_curve(
            root / "change_curve.png",
            model.curve_,
            model.smoothed_curve_,
            model.borders_,
            collapse(true_h, 5),
            [t for t in collapse(true_s, 5) if t not in true_h],
        )
        best = max((c for c in columns if c.startswith("hdloc")), key=lambda c: columns[c]["table"]["overall"])
        cm = np.array(columns[best]["confusion"])
        rp.plot_confusion(
            root / "confusion.png",
            cm,
            columns[best]["classes"],
            f"{best}: {100 * columns[best]['table']['overall']:.1f}% overall",
        )
        pics += ["change_curve.png", "confusion.png"]
    except Exception as exc:  # noqa: BLE001 - pictures are optional; say why they are missing
        print(f"note: plots skipped ({exc})")
    mapping = {int(k): v for k, v in m.get("model", {}).get("mapping", {}).items()}
    pics += _map_and_samples(root, columns, model, test, world, mapping)
    _markdown(root, m, by, world, pics)


def _realism_section(r: dict) -> str:
    """The report's comparison of the held-out tour with real footage (``metrics["realism"]``)."""
    from ...evaluation.realism import STATISTICS

    rows = "".join(
        f"| {name} | {r['frames'][k]} | {r['real'][k]} | {r['ratio'][k]} |\n" for k, name in STATISTICS.items()
    )
    e = r["emd"]
    return (
        f"The held-out tour against `{r['footage']}` ({r['n_frames'][0]} and {r['n_frames'][1]} frames, evenly "
        f"spaced; the footage scaled to {r['width']} pixels across).\n\n| | tour | footage | tour / footage |\n"
        "|---|---:|---:|---:|\n" + rows + f"\nEarth mover's distances of the histograms: hue {e['hue']}, saturation "
        f"{e['saturation']}, value {e['value']} (fractions of each channel's range).\n\n"
        "![the footage (top) and the tour](realism_sheet.png)"
    )


def _map_and_samples(root: Path, columns: dict, model, test, world: str, mapping: dict | None = None) -> list[str]:
    """The floor plan coloured by the recognised region of every test frame (Fig. 5-8), and sample
    frames beside their segmentations (Fig. 4-9)."""
    from ..tours import sim_worlds as _sim
    from . import plots as rp

    _sim()  # a clear error when sim_worlds is missing

    from sim_worlds.drive.mapview import draw_map
    from sim_worlds.plan.presets import world_floor

    res = columns["hdloc, 4 tours"]
    xy = np.array([[t["x"], t["y"]] for t, _, _ in res["results"]])
    regs = np.array([r.region for _, r, _ in res["results"]])
    palette = (np.array([colorsys_hsv(i / max(model.n_regions, 1)) for i in range(model.n_regions)]) * 255).astype(
        np.uint8
    )
    img = draw_map(world_floor(world), route=None, points=(xy, palette[regs]))
    ok = np.array([p == t for p, t in zip(res["predicted"], res["truth"])])
    img2 = draw_map(world_floor(world), route=None, points=(xy, np.where(ok[:, None], [40, 200, 40], [220, 40, 40])))
    w = img.shape[1]
    mapping = mapping or {}
    legend = [(palette[j], f"region {j}" + (f": {mapping[j]}" if j in mapping else "")) for j in range(model.n_regions)]
    panels = [
        rp.text_band("held-out tour: the region the thesis's method (4 tours) recognised at each frame's pose", w),
        img,
        rp.legend_band(legend, w, cell=150),
        rp.text_band("the same frames: right (green) or wrong (red) hallway", w),
        img2,
        rp.legend_band([((40, 200, 40), "right hallway"), ((220, 40, 40), "wrong hallway")], w, cell=150),
    ]
    rp.write_image(root / "map_regions.png", np.vstack(panels))
    pics = ["map_regions.png"]
    # sample frames beside their segmentations (Fig. 4-9)
    idx = np.linspace(0, len(test) - 1, 4).astype(int)
    cols = rp.percept_colours(model.percepts_)
    frames = [test[i][0] for i in idx]
    grids = [res["results"][i][1].labels for i in idx]
    caps = [f"frame {i}: {res['truth'][i]} -> {res['predicted'][i]}" for i in idx]
    rp.save_segmentation_samples(root / "segmentations.png", frames, grids, cols, caps)
    pics.append("segmentations.png")
    return pics


def _markdown(root: Path, m: dict, by: str, world: str, pics: list[str]) -> None:
    """``report.md``: Table 4-3, every method side by side, borders, pictures, timings."""
    from . import plots as rp

    names, rows = table_4_3(m)
    t1 = "| " + by + " | " + " | ".join(names) + " |\n|---|" + "---:|" * len(names) + "\n"
    t1 += "".join(f"| {lab} | " + " | ".join(f"{v:.1f}%" for v in vals) + " |\n" for lab, vals in rows)
    t2 = "| method | overall | macro | ms/frame |\n|---|---:|---:|---:|\n" + "".join(
        f"| {c} | {100 * v['overall']:.1f}% | {100 * v['macro']:.1f}% | {v['ms_per_frame']:.2f} |\n"
        for c, v in m["columns"].items()
    )
    b = m["borders"]
    t3 = "| against | detected | true | matched | precision | recall |\n|---|---:|---:|---:|---:|---:|\n" + "".join(
        f"| {k} changes | {v['detected']} | {v['true']} | {v['matched']} | {v['precision']:.2f} | {v['recall']:.2f} |\n"
        for k, v in b.items()
    )
    sections = [
        (
            "",
            f"# hdloc experiment: {world}\n\nTrained on {', '.join(m['train_tours'])}; tested on {m['test_tour']}; "
            f"frames {m['resolution'][0]}x{m['resolution'][1]}, camera `{m.get('camera', 'ideal')}`. "
            f"{m['model']['percepts']} percepts, {m['model']['regions']} regions (borders at frames "
            f"{m['model']['borders']}). {m['notes']}",
        ),
        (
            "Recognition per " + by + " (the thesis's Table 4-3)",
            verdict(m) + "\n\n" + t1 + "\nColumns named `hdloc, N tours` are the thesis's exact method; `hdloc places` "
            "recognises by remembered frames (docs/recognition.md).",
        ),
        *(
            [("The thesis's scoring: discovered areas located by pose (Table 4-3)", _protocol_markdown(m))]
            if "thesis_protocol" in m
            else []
        ),
        (
            "Methods side by side",
            t2
            + "\n"
            + verdict(m)
            + "\n\nThe oracle column uses the true hallways as regions, separating discovery errors from recognition "
            "errors.",
        ),
        (
            f"Region borders on the first training tour (±{m['border_tolerance_frames']} frames)",
            t3 + "\n![perceptual change](change_curve.png)",
        ),
        *([("Rendered frames beside real footage", _realism_section(m["realism"]))] if "realism" in m else []),
        ("Pictures", "\n".join(f"![{p}]({p})" for p in pics)),
        ("Timings", "\n".join(f"- {k}: {v:.1f}" for k, v in m["timings"].items())),
    ]
    rp.write_markdown(root / "report.md", sections)


def _protocol_markdown(m: dict) -> str:
    names, rows = protocol_table(m)
    t = "| area | " + " | ".join(names) + " |\n|---|" + "---:|" * len(names) + "\n"
    t += "".join(f"| {lab} | " + " | ".join(f"{v:.1f}%" for v in vals) + " |\n" for lab, vals in rows)
    return (
        "The truth of a test frame is the discovered area (region) of the first training tour's frame nearest "
        "to it, as the thesis scored its Table 4-3 (48.6 / 81.6 / 83.3 % after 1 / 3 / 4 tours); chance is "
        "always answering the most frequent area.\n\n" + t
    )


def colorsys_hsv(h: float) -> tuple[float, float, float]:
    import colorsys

    return colorsys.hsv_to_rgb(h, 0.8, 0.95)
