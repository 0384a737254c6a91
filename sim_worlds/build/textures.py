"""Seeded numpy textures with realistic fine variation (paint noise, grout, scuffs), so patch
histograms are not trivially clean. Every texture is ``(size, size, 3)`` uint8 and tiles
seamlessly; ``metres`` says how many metres one repeat spans."""

from __future__ import annotations

import functools
import hashlib
from collections import OrderedDict

import cv2
import numpy as np

from ..plan.floorplan import TileStyle, WallStyle

SIZE = 256

#: bytes of textures a process keeps for reuse (:func:`remembered`)
CACHE_BYTES = 256 * 2**20
_CACHE: OrderedDict = OrderedDict()  # key -> (result, the generator's state after it, its bytes)
_HELD = [0]  # bytes the cache holds


def _key_part(a):
    if isinstance(a, np.random.Generator):
        return ("rng", repr(a.bit_generator.state))
    if isinstance(a, (list, tuple)):
        return (type(a).__name__, tuple(map(_key_part, a)))
    if isinstance(a, np.ndarray):
        return (
            "array",
            a.shape,
            a.dtype.str,
            hashlib.blake2b(np.ascontiguousarray(a).tobytes(), digest_size=16).digest(),
        )
    return a


def _copy(result):
    if isinstance(result, np.ndarray):
        return result.copy()
    if isinstance(result, tuple):
        return tuple(_copy(r) for r in result)
    return result


def _size(result) -> int:
    if isinstance(result, np.ndarray):
        return result.nbytes
    return sum(_size(r) for r in result) if isinstance(result, tuple) else 0


def remembered(fn):
    """A texture function made once per process for the same arguments and the same state of its
    random generator: a later call gets a copy of the texture and leaves the generator where the
    first call left it, so a world built again (another set of objects, the same walls) is the
    same, byte for byte, without drawing its textures again (most of a world's build). At most
    :data:`CACHE_BYTES` are kept, the least recently used given up first."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        rngs = [a for a in (*args, *kwargs.values()) if isinstance(a, np.random.Generator)]
        key = (
            fn.__qualname__,
            tuple(map(_key_part, args)),
            tuple((k, _key_part(v)) for k, v in sorted(kwargs.items())),
        )
        try:
            hit = _CACHE.get(key)
        except TypeError:  # an argument that cannot be a key: made afresh
            return fn(*args, **kwargs)
        if hit is not None:
            _CACHE.move_to_end(key)
            result, states, _ = hit
            for r, st in zip(rngs, states):
                r.bit_generator.state = st
            return _copy(result)
        result = fn(*args, **kwargs)
        size = _size(result)
        _CACHE[key] = (_copy(result), [r.bit_generator.state for r in rngs], size)
        _HELD[0] += size
        while _HELD[0] > CACHE_BYTES and len(_CACHE) > 1:
            _HELD[0] -= _CACHE.popitem(last=False)[1][2]
        return result

    return wrapper


def forget_textures() -> int:
    """Forget the textures :func:`remembered` kept; returns how many there were."""
    n = len(_CACHE)
    _CACHE.clear()
    _HELD[0] = 0
    return n


def _smooth_noise(rng: np.random.Generator, size: int, scale: int, amp: float) -> np.ndarray:
    """Tileable low-frequency noise: blur wrapped white noise."""
    n = rng.standard_normal((size, size)).astype(np.float32)
    k = scale | 1
    big = np.pad(n, k, mode="wrap")
    big = cv2.GaussianBlur(big, (0, 0), scale / 2)
    out = big[k:-k, k:-k]
    return out / (out.std() + 1e-6) * amp


def _finish(img: np.ndarray, rng: np.random.Generator, fine: float = 0.02, scuffs: int = 0) -> np.ndarray:
    h, w = img.shape[:2]
    img = img * (1.0 + _smooth_noise(rng, max(h, w), 24, 0.03)[:h, :w])[..., None]
    img = img + rng.normal(0, fine, img.shape).astype(np.float32)
    for _ in range(scuffs):
        cy, cx = rng.integers(0, h), rng.integers(0, w)
        r = int(rng.integers(2, 6))
        yy, xx = np.ogrid[:h, :w]
        dist = np.hypot(((yy - cy + h // 2) % h) - h // 2, ((xx - cx + w // 2) % w) - w // 2)
        img = img * np.where(dist < r, 0.85, 1.0)[..., None]
    return np.clip(img * 255.0, 0, 255).astype(np.uint8)


@remembered
def wall_texture(style: WallStyle, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Texture of a wall style and the metres one repeat spans."""
    base = np.array(style.base, np.float32)
    acc = np.array(style.accent, np.float32)
    img = np.ones((SIZE, SIZE, 3), np.float32) * base
    metres = 2.0
    if style.pattern == "panels":
        metres = 2 * style.panel_width
        seam = max(2, SIZE // 80)
        for x0 in (0, SIZE // 2):
            img[:, x0 : x0 + seam] = acc
        img[SIZE // 2 : SIZE // 2 + seam // 2] = base * 0.93
    elif style.pattern == "brick":
        metres = 1.0
        rows = 8
        bh = SIZE // rows
        for r in range(rows):
            img[r * bh : r * bh + 2] = acc
            off = (SIZE // 8) if r % 2 else 0
            for x0 in range(off, SIZE + off, SIZE // 4):
                img[r * bh : (r + 1) * bh, x0 % SIZE : x0 % SIZE + 2] = acc
            img[r * bh + 2 : (r + 1) * bh] *= 1.0 + rng.normal(0, 0.04)
    elif style.pattern == "glass":
        img = img * (1.0 + _smooth_noise(rng, SIZE, 60, 0.08))[..., None]
    return _finish(img, rng, scuffs=3 if style.pattern in ("paint", "stripe") else 0), metres


@remembered
def tile_texture(style: TileStyle, rng: np.random.Generator, variation: float = 0.03) -> tuple[np.ndarray, float]:
    """Floor tiles with grout and a dark stripe row every ``stripe_every`` tiles; each tile's
    brightness varies by ``variation`` (a fraction)."""
    n = min(style.stripe_every, 16) if style.stripe_every < 1000 else 8
    metres = n * style.tile_size
    img = np.ones((SIZE, SIZE, 3), np.float32) * np.array(style.base, np.float32)
    px = SIZE // n
    for i in range(n):
        for j in range(n):
            img[i * px : (i + 1) * px, j * px : (j + 1) * px] *= 1.0 + rng.normal(0, variation)
    if style.stripe_every < 1000:  # stripes both ways, so every hallway crosses them
        img[0 : px // 2] = np.array(style.stripe, np.float32)
        img[:, 0 : px // 2] = np.array(style.stripe, np.float32)
    grout = np.array(style.base, np.float32) * 0.75
    for k in range(n):
        img[k * px : k * px + 1] = grout
        img[:, k * px : k * px + 1] = grout
    return _finish(img, rng, fine=0.015, scuffs=4), metres


@remembered
def ceiling_texture(rgb, rng: np.random.Generator, fissured: bool = False) -> tuple[np.ndarray, float]:
    """Acoustic ceiling tiles (0.6 m) with a metal grid; ``fissured``: the tiles' pits and
    fissures, and a T-bar grid 24 mm wide, as real suspended ceilings have."""
    img = np.ones((SIZE, SIZE, 3), np.float32) * np.array(rgb, np.float32)
    img += rng.normal(0, 0.03, (SIZE, SIZE, 1)).astype(np.float32)
    bar = 2
    if fissured:
        pits = rng.random((SIZE, SIZE)) < 0.06
        img[pits] *= 0.72
        for _ in range(60):  # short dark fissures
            y, x = rng.integers(0, SIZE, 2)
            ang = rng.uniform(0, np.pi)
            ln = int(rng.integers(3, 9))
            ys = (y + np.arange(ln) * np.sin(ang)).astype(int) % SIZE
            xs = (x + np.arange(ln) * np.cos(ang)).astype(int) % SIZE
            img[ys, xs] *= 0.7
        bar = 5  # 24 mm at 4.7 mm a texel
    for k in (0, SIZE // 2):
        img[k : k + bar] = 0.6
        img[:, k : k + bar] = 0.6
    return _finish(img, rng, fine=0.01), 1.2


@remembered
def poster_texture(rng: np.random.Generator, bold: bool = True) -> np.ndarray:
    """A poster. ``bold``: saturated colour blocks covering most of it (a grid of 2-3 × 2-4 blocks of
    evenly spread hues, on a thin white margin) — what a colour feature sees at once; otherwise the
    pale kind: six small random blocks on white, mostly white (the ``pale_poster`` object)."""
    img = np.ones((SIZE, SIZE, 3), np.float32) * 0.95
    if not bold:
        for _ in range(6):
            y0, x0 = rng.integers(0, SIZE - 40, 2)
            h, w = rng.integers(20, 120, 2)
            img[y0 : y0 + h, x0 : x0 + w] = rng.uniform(0, 1, 3)
        return _finish(img, rng, fine=0.01)
    import colorsys

    rows, cols = int(rng.integers(2, 4)), int(rng.integers(2, 5))
    margin, gap = SIZE // 24, SIZE // 128
    hue0 = float(rng.uniform(0, 1))
    ys = np.linspace(margin, SIZE - margin, rows + 1).astype(int)
    xs = np.linspace(margin, SIZE - margin, cols + 1).astype(int)
    order = rng.permutation(rows * cols)
    for k in range(rows * cols):
        r, c = divmod(k, cols)
        hue = (hue0 + order[k] / (rows * cols)) % 1.0
        rgb = colorsys.hsv_to_rgb(hue, float(rng.uniform(0.8, 1.0)), float(rng.uniform(0.75, 1.0)))
        img[ys[r] + gap : ys[r + 1] - gap, xs[c] + gap : xs[c + 1] - gap] = rgb
    return _finish(img, rng, fine=0.01)


# ------------------------------------------------------------------------------------ fittings
# The textures of sim_worlds.plan.fittings: what a door, a board or a sign looks like at the scale of a
# 15-pixel patch. Each returns a (h, w, 3) uint8 image mapped once onto a box's face.

WOODS = ((0.55, 0.36, 0.20), (0.70, 0.52, 0.32), (0.42, 0.28, 0.18), (0.78, 0.66, 0.48))


def _grain(rng: np.random.Generator, h: int, w: int, along: int, amp: float) -> np.ndarray:
    """Wood grain: noise stretched ``along`` times along the rows (vertical grain), with fine streaks."""
    n = rng.standard_normal((h // along + 2, w)).astype(np.float32)
    n = cv2.resize(n, (w, h), interpolation=cv2.INTER_CUBIC)
    n = cv2.GaussianBlur(n, (0, 0), sigmaX=1.2, sigmaY=3)
    return n / (n.std() + 1e-6) * amp


@remembered
def wood_texture(rng: np.random.Generator, tone: int, h: int = 512, w: int = 224, panel: bool = False) -> np.ndarray:
    """A wooden door leaf (or a bench's slats): grain, a varnish sheen, and for a door a kick plate
    at its foot and, with ``panel``, a narrow dark glass vision panel."""
    base = np.array(WOODS[tone % len(WOODS)], np.float32)
    img = np.ones((h, w, 3), np.float32) * base
    img *= (1.0 + _grain(rng, h, w, 24, 0.09) + _smooth_noise(rng, max(h, w), 40, 0.04)[:h, :w])[..., None]
    if panel:
        y0, x0 = int(h * 0.14), int(w * 0.6)
        img[y0 : y0 + int(h * 0.32), x0 : x0 + int(w * 0.16)] = (0.16, 0.19, 0.22)
        img[y0 : y0 + int(h * 0.32), x0 : x0 + 2] = 0.55
    img[int(h * 0.9) :] = 0.62  # the kick plate
    img[int(h * 0.9) : int(h * 0.9) + 2] = 0.4
    return _finish(img, rng, fine=0.02, scuffs=2)


@remembered
def plate_texture(number: int) -> np.ndarray:
    """A room-number plate: white digits on a dark grey plate."""
    img = np.full((48, 64, 3), 60, np.uint8)
    cv2.putText(img, str(number), (4, 34), cv2.FONT_HERSHEY_SIMPLEX, 0.85, (235, 235, 235), 2, cv2.LINE_AA)
    return img


@remembered
def sign_texture() -> np.ndarray:
    """An exit sign: white letters on green."""
    img = np.zeros((64, 160, 3), np.uint8)
    img[:] = (20, 150, 70)
    cv2.putText(img, "EXIT", (14, 48), cv2.FONT_HERSHEY_SIMPLEX, 1.5, (245, 250, 245), 4, cv2.LINE_AA)
    return img


@remembered
def board_texture(rng: np.random.Generator) -> np.ndarray:
    """A cork bulletin board with 4-9 papers pinned to it, each with lines of 'text'."""
    h, w = 256, 352
    img = np.ones((h, w, 3), np.float32) * np.array((0.62, 0.44, 0.27), np.float32)
    img *= (1.0 + rng.normal(0, 0.08, (h, w)).astype(np.float32))[..., None]
    papers = ((0.95, 0.95, 0.93), (0.98, 0.95, 0.62), (0.75, 0.88, 0.98), (0.98, 0.78, 0.82), (0.80, 0.95, 0.75))
    for _ in range(int(rng.integers(4, 10))):
        ph, pw = int(rng.integers(60, 130)), int(rng.integers(45, 100))
        y0, x0 = int(rng.integers(4, h - ph - 4)), int(rng.integers(4, w - pw - 4))
        paper = np.array(papers[int(rng.integers(len(papers)))], np.float32)
        img[y0 : y0 + ph, x0 : x0 + pw] = paper
        if rng.random() < 0.4:  # a coloured heading
            img[y0 + 6 : y0 + 16, x0 + 5 : x0 + pw - 5] = rng.uniform(0.1, 0.8, 3)
        for yy in range(y0 + 22, y0 + ph - 6, 7):
            xe = x0 + 5 + int((pw - 10) * rng.uniform(0.5, 1.0))
            img[yy : yy + 2, x0 + 5 : xe] = 0.25
        pin = rng.uniform(0, 1, 3)
        img[y0 + 2 : y0 + 6, x0 + pw // 2 - 2 : x0 + pw // 2 + 2] = pin
    return _finish(img, rng, fine=0.015)


@remembered
def cabinet_texture(rng: np.random.Generator) -> np.ndarray:
    """A fire-extinguisher cabinet's front: a white frame, dark glass, the red extinguisher behind it."""
    h, w = 192, 112
    img = np.ones((h, w, 3), np.float32) * 0.9
    img[10 : h - 10, 10 : w - 10] = (0.22, 0.24, 0.26)
    img[40 : h - 24, 36 : w - 36] = (0.80, 0.10, 0.08)
    img[28:40, 46 : w - 46] = 0.1
    img[14:22, 14 : w - 14] = (0.8, 0.1, 0.1)  # the red label band
    return _finish(img, rng, fine=0.015)


@remembered
def locker_texture(rng: np.random.Generator, colour: int) -> np.ndarray:
    """A locker door: painted steel with louvres at its top and foot and a handle."""
    base = np.array(((0.30, 0.42, 0.62), (0.55, 0.57, 0.58), (0.62, 0.25, 0.18))[colour % 3], np.float32)
    h, w = 384, 96
    img = np.ones((h, w, 3), np.float32) * base
    for y in list(range(24, 84, 10)) + list(range(h - 70, h - 20, 10)):
        img[y : y + 4, 18 : w - 18] = base * 0.35
    img[h // 2 - 16 : h // 2 + 16, w - 26 : w - 18] = 0.75
    img[:, :2] = base * 0.5
    img[:, -2:] = base * 0.5
    return _finish(img, rng, fine=0.02, scuffs=1)


@remembered
def vent_texture() -> np.ndarray:
    """A square ceiling diffuser: concentric slots."""
    img = np.full((96, 96, 3), 205, np.uint8)
    for k in range(8, 44, 9):
        cv2.rectangle(img, (k, k), (95 - k, 95 - k), (95, 95, 95), 3)
    return img


@remembered
def troffer_texture() -> np.ndarray:
    """A fluorescent troffer seen from below: a bright diffuser in a grey frame, crossed by
    louvres (the lamp's colour and brightness come from its material and the day)."""
    img = np.full((64, 192, 3), 255, np.uint8)
    img[:5], img[-5:], img[:, :5], img[:, -5:] = 150, 150, 150, 150
    for x in (64, 128):
        img[:, x - 2 : x + 2] = 175
    img[30:34] = 190
    return img


@remembered
def add_grain(
    img: np.ndarray, rng: np.random.Generator, amp: float = 0.08, chroma: float = 0.03, flecks: float = 0.04
) -> np.ndarray:
    """Paint roughness, pigment and dirt at the scale of a few pixels: multiplicative noise on
    2-texel grains in brightness (``amp``) and, smaller, in each channel (``chroma``), and a
    sprinkle of darker and lighter flecks (terrazzo, dirt, wear) on a ``flecks`` share of texels."""
    h, w = img.shape[:2]
    x = img.astype(np.float32) / 255.0

    def grains(*extra):
        n = rng.standard_normal((h // 2 + 1, w // 2 + 1, *extra)).astype(np.float32)
        return np.repeat(np.repeat(n, 2, 0), 2, 1)[:h, :w]

    x = x * (1.0 + amp * grains())[..., None] * (1.0 + chroma * grains(3))
    fl = rng.random((h, w)) < flecks
    x[fl] *= rng.uniform(0.55, 1.35, (int(fl.sum()), 1)).astype(np.float32)
    return np.clip(x * 255.0, 0, 255).astype(np.uint8)


def _fold(a: np.ndarray, pad: int) -> np.ndarray:
    """Fold a map drawn on a canvas padded by ``pad`` back onto its core, wrapping, so marks
    crossing an edge continue on the far side (the texture still tiles)."""
    h, w = a.shape[0] - 2 * pad, a.shape[1] - 2 * pad
    out = np.zeros((h, w) + a.shape[2:], a.dtype)
    ys = (np.arange(a.shape[0]) - pad) % h
    xs = (np.arange(a.shape[1]) - pad) % w
    np.add.at(out, (ys[:, None], xs[None, :]), a)
    return out


@remembered
def add_wear(img: np.ndarray, rng: np.random.Generator, scuffs: int = 40, stains: int = 6) -> np.ndarray:
    """Scuffs and stains: ``scuffs`` short dark strokes near the horizontal (shoe, cart and chair
    marks, 4-40 texels long, 1-2 wide) and ``stains`` soft blotches tinted brown or grey (spills,
    water, handprints). Marks wrap at the edges, so the texture still tiles."""
    h, w = img.shape[:2]
    pad = 48
    dark = np.zeros((h + 2 * pad, w + 2 * pad), np.float32)
    for _ in range(scuffs):
        y0, x0 = int(rng.integers(pad, pad + h)), int(rng.integers(pad, pad + w))
        ang, ln = rng.normal(0.0, 0.25), float(rng.uniform(4, 40))
        p1 = (int(x0 + ln * np.cos(ang)), int(y0 + ln * np.sin(ang)))
        cv2.line(dark, (x0, y0), p1, float(rng.uniform(0.25, 0.6)), int(rng.integers(1, 3)), cv2.LINE_AA)
    tint = np.zeros((h + 2 * pad, w + 2 * pad, 3), np.float32)
    for _ in range(stains):
        blot = np.zeros(dark.shape, np.float32)
        centre = (int(rng.integers(pad, pad + w)), int(rng.integers(pad, pad + h)))
        axes = (int(rng.integers(4, 20)), int(rng.integers(3, 14)))
        cv2.ellipse(blot, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1.0, -1)
        blot = cv2.GaussianBlur(blot, (0, 0), float(rng.uniform(1.5, 4.0))) * float(rng.uniform(0.12, 0.3))
        colour = np.array([0.45, 0.33, 0.2] if rng.random() < 0.6 else [0.35, 0.35, 0.35], np.float32)
        tint += blot[..., None] * (1.0 - colour)
    fac = (1.0 - np.clip(_fold(dark, pad), 0, 0.8))[..., None] * (1.0 - np.clip(_fold(tint, pad), 0, 0.8))
    return np.clip(img.astype(np.float32) * fac, 0, 255).astype(np.uint8)
