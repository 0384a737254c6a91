import os
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture
def rng():
    """One seeded generator per test (never global state)."""
    return np.random.default_rng(12345)


def blocky_frame(rng, h=120, w=160, n_colours=6, block=20):
    """A frame of flat colour blocks plus a little noise: few bins per patch, like a corridor."""
    palette = rng.integers(0, 256, size=(n_colours, 3))
    gh, gw = -(-h // block), -(-w // block)
    idx = rng.integers(0, n_colours, size=(gh, gw))
    img = palette[idx].repeat(block, 0).repeat(block, 1)[:h, :w]
    img = img + rng.integers(-6, 7, size=img.shape)
    return np.ascontiguousarray(np.clip(img, 0, 255).astype(np.uint8))


@pytest.fixture
def frame(rng):
    return blocky_frame(rng)
