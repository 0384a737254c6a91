"""Which stretches of a plan copy which trained ones: the perceptual aliasing a colour feature cannot
tell apart, read from the plans' materials (never from a rendered picture or a score)."""

from __future__ import annotations

from ..errors import SpecError

__all__ = ["LOOKALIKE_RGB", "stretch_lookalikes", "lookalike_of"]

LOOKALIKE_RGB = 0.05
"""Two colours of a plan are the same paint when no channel differs by more than this."""


def _same(a, b) -> bool:
    return all(abs(float(x) - float(y)) <= LOOKALIKE_RGB for x, y in zip(a, b))


def _looks(plan, label: str) -> tuple:
    """What a colour feature sees of a stretch: its wall's base colour, the floor's tile and stripe
    colours, the ceiling's colour (or none, for a stretch open to the sky)."""
    for h in plan.hallways:
        for st in h.stretches:
            if st.label == label:
                ceiling = None if label in plan.outdoor else plan.ceiling_rgb
                return st.wall.base, plan.tiles.base, plan.tiles.stripe, ceiling
    raise KeyError(f"{plan.name!r} has no stretch {label!r}")


def stretch_lookalikes(plan, trained: dict) -> dict:
    """Each stretch label of ``plan`` → the trained stretch it copies, or ``None``.

    ``trained`` maps trained floor plans' names to ``(plan, labels)``: the stretches a training tour
    drove. A stretch copies a trained one when its wall paint, the floor's tiles and the ceiling are
    the same colours (``LOOKALIKE_RGB``): wall patterns and accents (panels, seams, stripes), lamps
    and skylights are not compared, so X2's blue panels copy H1's blue paint. A trained stretch
    copies itself. The rule reads the plans' materials, never a rendered picture or a score."""
    out = {}
    for h in plan.hallways:
        for st in h.stretches:
            if st.label in out:
                continue
            mine = _looks(plan, st.label)
            match = None
            for other, labels in trained.values():
                if other.name == plan.name and st.label in labels:
                    match = st.label
                    break
                for lab in sorted(labels):
                    theirs = _looks(other, lab)
                    if (mine[3] is None) == (theirs[3] is None) and all(
                        _same(a, b) for a, b in zip(mine, theirs) if a is not None
                    ):
                        match = match or lab
            out[st.label] = match
    return out


def lookalike_of(
    tour_world: str, tour_stretches, train_world: str, train_stretches, tour_floors=None, train_floors=None
) -> list:
    """Per frame of a tour: the trained stretch (of the training tour, on ``train_world``) its
    stretch copies (:func:`stretch_lookalikes`), or ``None`` when its stretch looks like none.
    On a building of several floors, ``tour_floors`` (``train_floors``) give each frame's floor."""
    from .presets import world_building, world_floor

    def plans(world, floors, n):
        b = world_building(world)
        if b is None:
            return [world_floor(world)] * n
        if floors is None:
            raise SpecError(f"{world!r} is a building of several floors: give each frame's floor")
        storeys = {fp.level: fp for fp in b.storeys()}
        return [storeys[int(f)] for f in floors]

    tour_stretches, train_stretches = list(tour_stretches), list(train_stretches)
    trained: dict = {}
    for plan, label in zip(plans(train_world, train_floors, len(train_stretches)), train_stretches):
        trained.setdefault(plan.name, (plan, set()))[1].add(label)
    tables: dict = {}
    out = []
    for plan, label in zip(plans(tour_world, tour_floors, len(tour_stretches)), tour_stretches):
        if plan.name not in tables:
            tables[plan.name] = stretch_lookalikes(plan, trained)
        out.append(tables[plan.name].get(label))
    return out
