"""Named lighting conditions: how strong the sun through skylights and windows is, how bright
the lamps are (and at night, which are off or flicker), and small colour casts. A tour adds seeded
per-tour jitter."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import SpecError

__all__ = ["Day", "DAYS", "DAYLIGHT", "list_days", "get_day"]


@dataclass(frozen=True)
class Day:
    """Multipliers on the base light of each kind of source (1 = the building's design value)."""

    name: str
    sky: float  # skylights and open sky: light and panel brightness
    window: float  # windows at hallway ends
    lamp: float  # fluorescent ceiling lamps
    ambient: float  # fill light everywhere
    sky_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    lamp_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    lamps_off: float = 0.0  # the share of lamps switched off (a tour draws which, seeded)
    flicker: float = 0.0  # the share of lamps that flicker: each off in a third of the frames (seeded per frame)

    def jittered(self, rng: np.random.Generator, amount: float = 0.05) -> Day:
        """The same day with small seeded variation of every strength and tint."""
        j = lambda v: float(v * (1.0 + rng.uniform(-amount, amount)))  # noqa: E731
        t = lambda c: tuple(float(x * (1.0 + rng.uniform(-amount / 2, amount / 2))) for x in c)  # noqa: E731
        return replace(
            self,
            sky=j(self.sky),
            window=j(self.window),
            lamp=j(self.lamp),
            ambient=j(self.ambient),
            sky_tint=t(self.sky_tint),
            lamp_tint=t(self.lamp_tint),
        )


DAYS: dict[str, Day] = {
    "sunny": Day("sunny", sky=1.0, window=1.0, lamp=1.0, ambient=1.0, sky_tint=(1.0, 0.97, 0.88)),
    "cloudy": Day("cloudy", sky=0.35, window=0.45, lamp=1.0, ambient=0.95, sky_tint=(0.92, 0.95, 1.0)),
    "overcast": Day("overcast", sky=0.2, window=0.3, lamp=0.95, ambient=0.9, sky_tint=(0.88, 0.9, 0.95)),
    "evening": Day(
        "evening", sky=0.08, window=0.15, lamp=0.9, ambient=0.8, sky_tint=(1.0, 0.75, 0.55), lamp_tint=(1.0, 0.95, 0.85)
    ),
    # no daylight: the hallway lamps only, some of them off and some flickering
    "night": Day(
        "night", sky=0.0, window=0.0, lamp=0.85, ambient=0.35, lamp_tint=(1.0, 0.93, 0.8), lamps_off=0.2, flicker=0.1
    ),
}


#: the days with daylight, for the studies that compare days (night is a condition of its own)
DAYLIGHT = ("sunny", "cloudy", "overcast", "evening")


def list_days(daylight: bool = False) -> list[str]:
    """Names accepted by ``--day`` (``daylight``: only the days with daylight)."""
    return [d for d in DAYS if not daylight or d in DAYLIGHT]


def get_day(name: str | Day) -> Day:
    if isinstance(name, Day):
        return name
    if name not in DAYS:
        raise SpecError(f"unknown day {name!r}; choose one of {list_days()}")
    return DAYS[name]
