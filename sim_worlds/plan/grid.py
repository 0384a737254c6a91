"""The patch grid every mask and truth grid uses: hdloc's defaults (15-pixel patches every 10 pixels)."""

GRID_PATCH, GRID_HOP = 15, 10

#: what each geom of a world is (``World.geom_kind`` indexes this)
GEOM_KINDS = (
    "floor",
    "ceiling",
    "wall",
    "band",
    "lamp",
    "skylight",
    "window",
    "object",
    "fixture",
    "detail",
    "lift",
    "stairs",
    "person",
)
