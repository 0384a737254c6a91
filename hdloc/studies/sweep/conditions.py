"""Conditions that break recognisers, as changes to a cell's test tour: night, another lane, the other
direction, another robot's camera, people, moved things — one name, or several joined by ``+`` (``night+reverse``)."""

from __future__ import annotations

import dataclasses

from ...errors import InputError

__all__ = ["CONDITIONS", "parse_conditions", "condition_changes", "with_condition"]

#: condition name -> what it changes in the test tour's ``TourSpec`` (and what it is)
CONDITIONS: dict[str, tuple[dict, str]] = {
    "plain": ({}, "the test tour as the cell names it"),
    "night": ({"day": "night", "camera": "night"}, "no daylight, lamps off or flickering; a grey high-gain camera"),
    "lamps": ({"day": "night"}, "no daylight, lamps off or flickering; the sweep's camera"),
    "lane": ({"lane": 0.6}, "0.6 m left of the centre line"),
    "lane-right": ({"lane": -0.6}, "0.6 m right of the centre line"),
    "reverse": ({"reverse": True}, "the route driven the other way round"),
    "rig-low": ({"rig": "low"}, "a small robot's camera: 0.4 m high, level, 55° field of view"),
    "rig-tall": ({"rig": "tall"}, "a service robot's camera: 1.3 m high, 12° down"),
    "people": ({"people": 12}, "12 people walking the hallways"),
    "crowd": ({"people": 40}, "40 people walking the hallways"),
    "clutter": ({"clutter": True}, "carts, chairs, boxes and bins against the walls, placed anew"),
}


def condition_changes(name: str) -> dict:
    """The ``TourSpec`` fields condition ``name`` (``a+b``: both) sets on the test tour."""
    changes: dict = {}
    for part in name.split("+"):
        if part not in CONDITIONS:
            raise InputError(f"unknown condition {part!r}; choose from {', '.join(CONDITIONS)} (joined by '+')")
        for k, v in CONDITIONS[part][0].items():
            if k in changes and changes[k] != v:
                raise InputError(f"condition {name!r} sets {k} twice ({changes[k]!r} and {v!r})")
            changes[k] = v
    return changes


def parse_conditions(text: str) -> tuple[str, ...]:
    """``"plain,night,lane+reverse"`` → condition names (each checked)."""
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise InputError("--conditions names no condition")
    for n in names:
        condition_changes(n)
    return tuple(dict.fromkeys(names))


def with_condition(spec, name: str):
    """The ``TourSpec`` ``spec`` under condition ``name`` (``plain``: ``spec`` itself)."""
    changes = condition_changes(name)
    return dataclasses.replace(spec, **changes) if changes else spec
