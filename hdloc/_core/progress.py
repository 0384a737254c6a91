"""Progress bars on long work (training, fitting memories: minutes at 720×480)."""

from __future__ import annotations


def progress(it, on: bool, desc: str, leave: bool = True):
    """``it``, with a tqdm bar over its frames when ``on``; ``leave=False`` clears the bar when done
    (the inner steps of a longer job)."""
    if not on:
        return it
    from tqdm.auto import tqdm

    return tqdm(it, desc=desc, unit="frame", leave=leave)
