"""``hdloc train``: train on the first tour, update with the others."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ..config import LocationConfig, PlaceConfig
from ..errors import InputError
from ..recognition.model import train_location_model
from ._common import check_new_file, check_size, frame_size, open_tour


def cmd_train(
    tours: Sequence[str],
    out: str,
    force: bool,
    oracle: bool,
    seed: int,
    by: str = "hallway",
    split: bool = False,
    percepts: str = "thesis",
    places: PlaceConfig | None = None,
) -> dict:
    """Train on the first tour, update with the others; with ``split``, each further tour first
    cuts the regions it shows should be two (:meth:`~hdloc.NoveltyMonitor.split_regions`);
    ``percepts`` is the setting of :meth:`~hdloc.LocationConfig.for_tour`; ``places`` the place
    memory's settings (saved with the model)."""
    out_p = Path(out)
    check_new_file(out_p, force)
    if split and oracle:
        raise InputError(
            "--split cuts discovered regions; the oracle's regions are the true ones: drop one of --split, "
            "--oracle-regions"
        )
    first = open_tour(tours[0], need_truth=oracle)
    w, h = frame_size(first)
    cfg = LocationConfig.for_tour(len(first), w, h, percepts=percepts)
    regions, names = None, None
    if oracle:
        labels = first.column(by)
        names = sorted(set(labels))
        regions = [names.index(x) for x in labels]
    model = train_location_model(first.frames(), cfg, seed=seed, progress=True, regions=regions)
    if not split:  # recognition by remembered frames, saved with the model (further tours join it in update)
        model.fit_places(first.frames(), places, progress=True)
    monitor = _split_monitor(model, first, tours[0]) if split and len(tours) > 1 else None
    splits = []
    for t in tours[1:]:
        tour = open_tour(t, need_truth=oracle)
        lab = [names.index(x) if x in names else -1 for x in tour.column(by)] if oracle else None
        if lab is not None and min(lab) < 0:
            raise InputError(f"{t} visits {by}s the first tour does not; oracle regions need the same {by}s")
        if monitor is not None:
            check_size(tour, t, model)
            for c in monitor.split_regions(tour.frames(), progress=True):
                splits.append(
                    {
                        "tour": str(t),
                        "region": c.region,
                        "regions": c.regions,
                        "training_borders": list(c.training_borders),
                    }
                )
        model.update(tour.frames(), labels=lab, progress=True)
    model.info_.trained_on = [os.path.abspath(t) for t in tours]  # found again from any directory
    if names:
        model.info_.region_names = list(names)
    if split:  # the splits renumber regions: the place memory is labelled by the final ones
        model.fit_places(first.frames(), places, progress=True)
    model.save(out_p)
    return {"model": str(out_p), "regions": model.n_regions, "percepts": model.n_percepts, "splits": splits}


def _split_monitor(model, first, name: str):
    """A monitor of the first tour's frames (sharing ``model``) that lines further tours up with it."""
    from ..novelty.monitor import MonitorConfig, NoveltyMonitor

    print(f"remembering the {len(first)} frames of {name} to line the further tours up with them ...", flush=True)
    return NoveltyMonitor(model, MonitorConfig(lighting=False)).fit(first.frames(), progress=True)


def run(a) -> None:
    """``hdloc train`` with parsed arguments."""
    places = PlaceConfig(shift=a.shift, mirror=a.mirror)
    info = cmd_train(
        a.tours, a.out, a.force, a.oracle_regions, a.seed, a.by, split=a.split, percepts=a.percepts, places=places
    )
    for sp in info["splits"]:
        print(
            f"{sp['tour']} split region {sp['region']} at training frame(s) {sp['training_borders']}: now "
            f"regions {sp['regions']}"
        )
    if a.split and not info["splits"]:
        print("no region to split")
    print(f"wrote {info['model']}: {info['percepts']} percepts, {info['regions']} regions")
