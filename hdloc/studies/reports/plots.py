"""Pictures and the Markdown summary of an evaluation (matplotlib, from the ``report`` extra)."""

from __future__ import annotations

import colorsys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..._core.atomic import atomic_open, write_bytes_atomic, write_text_atomic
from ...errors import InputError, MissingDependencyError

__all__ = [
    "percept_colours",
    "save_figure",
    "write_image",
    "plot_change_curve",
    "plot_confusion",
    "plot_novelty_timeline",
    "save_object_sheet",
    "save_segmentation_samples",
    "write_markdown",
]


def save_figure(fig, path: Path) -> None:
    """A matplotlib figure as a PNG (or the suffix's format), written atomically."""
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format=Path(path).suffix.lstrip(".") or "png")


def write_image(path: Path, rgb: np.ndarray) -> None:
    """An RGB image as the suffix's format (PNG, JPEG), written atomically."""
    import cv2

    ok, buf = cv2.imencode(Path(path).suffix or ".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise InputError(f"cannot encode an image as {Path(path).suffix!r}: name a .png or .jpg file")
    write_bytes_atomic(path, buf.tobytes())


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise MissingDependencyError("matplotlib", "the report's pictures", extra="report") from exc
    return plt


def percept_colours(means: np.ndarray, hue_bins: int = 100, sat_bins: int = 10, val_bins: int = 10) -> np.ndarray:
    """An RGB colour (uint8) per percept: the weighted average of its bins' HSV centres."""
    n = hue_bins * sat_bins * val_bins
    out = np.zeros((means.shape[0], 3), np.uint8)
    b = np.arange(n)
    h = (b // (sat_bins * val_bins) + 0.5) / hue_bins
    s = ((b // val_bins) % sat_bins + 0.5) / sat_bins
    v = (b % val_bins + 0.5) / val_bins
    rgb = np.array([colorsys.hsv_to_rgb(*x) for x in zip(h, s, v)])
    for i, m in enumerate(means[:, :n]):
        w = np.maximum(m, 0) ** 2
        out[i] = np.clip(w @ rgb / max(w.sum(), 1e-12) * 255, 0, 255).astype(np.uint8)
    return out


def plot_change_curve(
    path: Path,
    raw: np.ndarray,
    smoothed: np.ndarray,
    borders: Sequence[int],
    true: Sequence[int],
    true_minor: Sequence[int] = (),
) -> None:
    """The perceptual-change curve with detected and true borders (the thesis's Fig. 4-7)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 3.2), dpi=110)
    ax.plot(raw, color="0.7", lw=0.8, label="r_n")
    ax.plot(smoothed, color="C0", lw=1.5, label="smoothed")
    for i, t in enumerate(true):
        ax.axvline(t, color="C2", ls="--", lw=1.2, label="true hallway change" if i == 0 else None)
    for i, t in enumerate(true_minor):
        ax.axvline(t, color="C2", ls=":", lw=1.0, label="true stretch change" if i == 0 else None)
    for i, b in enumerate(borders):
        ax.axvline(b, color="C3", lw=1.5, label="detected border" if i == 0 else None)
    ax.set_xlabel("frame")
    ax.set_ylabel("chamfer distance")
    ax.legend(loc="upper right", fontsize=7, ncol=5)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def plot_confusion(path: Path, matrix: np.ndarray, classes: Sequence[str], title: str) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(1 + 0.6 * len(classes), 1 + 0.55 * len(classes)), dpi=110)
    rows = matrix / np.maximum(matrix.sum(1, keepdims=True), 1)
    ax.imshow(rows, cmap="Blues", vmin=0, vmax=1)
    ax.set_xticks(range(len(classes)), classes, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(classes)), classes, fontsize=8)
    for i in range(len(classes)):
        for j in range(len(classes)):
            if matrix[i, j]:
                ax.text(
                    j,
                    i,
                    str(matrix[i, j]),
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="white" if rows[i, j] > 0.5 else "black",
                )
    ax.set_xlabel("recognised")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def save_segmentation_samples(
    path: Path,
    frames: Sequence[np.ndarray],
    label_grids: Sequence[np.ndarray],
    colours: np.ndarray,
    captions: Sequence[str],
) -> None:
    """Frames beside their percept segmentations (the thesis's Fig. 4-9), under a title, with a legend:
    a swatch per percept in its colour (the average colour of its bins), numbered, with the share of
    the shown patches it labels."""
    import cv2

    rows = []
    for f, g, cap in zip(frames, label_grids, captions):
        seg = colours[g]
        seg = cv2.resize(seg, (f.shape[1], f.shape[0]), interpolation=cv2.INTER_NEAREST)
        row = np.hstack([f, seg])
        cv2.putText(row, cap, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        rows.append(row)
    width = rows[0].shape[1] if rows else 640
    title = "frames (left) and their percept segmentations (right): each patch in its percept's colour"
    labels = np.concatenate([np.asarray(g).ravel() for g in label_grids]) if label_grids else np.zeros(0, int)
    share = np.bincount(labels, minlength=len(colours)) / max(labels.size, 1)
    legend = [(colours[i], f"{i}: {100 * share[i]:.0f}%") for i in range(len(colours))]
    img = np.vstack([text_band(title, width), *rows, legend_band(legend, width)])
    write_image(path, img)


def text_band(text: str, width: int, height: int = 26) -> np.ndarray:
    """A dark band of ``width`` pixels with ``text`` in white (a picture's title)."""
    import cv2

    band = np.full((height, width, 3), 30, np.uint8)
    scale = min(0.5, 0.5 * width / max(8.5 * len(text), 1))
    cv2.putText(band, text, (6, height - 9), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return band


def legend_band(items, width: int, cell: int = 92, height: int = 22) -> np.ndarray:
    """Rows of colour swatches, each followed by its label: ``items`` are ``(rgb, text)``."""
    import cv2

    per_row = max(1, width // cell)
    n_rows = max(1, -(-len(items) // per_row))
    band = np.full((n_rows * height + 4, width, 3), 30, np.uint8)
    for k, (rgb, text) in enumerate(items):
        r, c = divmod(k, per_row)
        y, x = 2 + r * height, c * cell + 6
        band[y + 3 : y + height - 3, x : x + 16] = np.asarray(rgb, np.uint8)
        cv2.putText(
            band, text, (x + 20, y + height - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA
        )
    return band


def plot_novelty_timeline(
    path: Path,
    distance: Sequence[float],
    threshold: float,
    events: Sequence[tuple[int, int]],
    truth: Sequence[tuple[int, int]] = (),
    object_frames: Sequence[int] = (),
) -> None:
    """The nearest-remembered-frame distance along a tour, its threshold, the novel regions
    found (shaded) and, when known, the untrained stretches (bars) and frames with objects."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 3.2), dpi=110)
    ax.plot(distance, color="C0", lw=1.0, label="distance to the nearest remembered frame")
    ax.axhline(threshold, color="C3", ls="--", lw=1.0, label="threshold (a)")
    for i, (a, b) in enumerate(events):
        ax.axvspan(a, b, color="C1", alpha=0.25, label="novel region found" if i == 0 else None)
    for i, (a, b) in enumerate(truth):
        ax.plot(
            [a, b],
            [-0.05, -0.05],
            color="C2",
            lw=5,
            solid_capstyle="butt",
            label="untrained stretch (truth)" if i == 0 else None,
        )
    if len(object_frames):
        ax.plot(object_frames, np.full(len(object_frames), 2.02), "|", color="C4", ms=6, label="novel object seen")
    ax.set_ylim(-0.12, 2.1)
    ax.set_xlabel("frame")
    ax.set_ylabel("L1 distance")
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def save_object_sheet(
    path: Path,
    frames: Sequence[np.ndarray],
    bboxes: Sequence[tuple[int, int, int, int]],
    config,
    captions: Sequence[str],
    per_row: int = 4,
) -> None:
    """Frames with a box around a confirmed novel object (``bbox`` in patch cells of ``config``'s grid)."""
    import cv2

    tiles = []
    for f, (r0, c0, r1, c1), cap in zip(frames, bboxes, captions):
        img = np.ascontiguousarray(f.copy())
        hop, size = config.hop, config.patch_size
        cv2.rectangle(img, (c0 * hop, r0 * hop), (c1 * hop + size, r1 * hop + size), (255, 0, 255), 2)
        cv2.putText(img, cap, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    while len(tiles) % per_row:
        tiles.append(np.zeros_like(tiles[0]))
    sheet = np.vstack([np.hstack(tiles[i : i + per_row]) for i in range(0, len(tiles), per_row)])
    write_image(path, sheet)


def write_markdown(path: Path, sections: list[tuple[str, str]]) -> None:
    text = "\n\n".join(f"## {title}\n\n{body}" if title else body for title, body in sections)
    write_text_atomic(path, text + "\n")
