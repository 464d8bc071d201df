"""Scripted players, over feature arrays (one game: shape (4,); a batch: shape (n, 4)).

Features are the write-up's (Vm, Bm, Dt, Bt): monkey velocity, monkey bottom,
tree distance, tree-gap bottom (see `SwingyGame.features`).
"""

from __future__ import annotations

import numpy as np


def simple_rule(features: np.ndarray, margin: float = 40.0) -> np.ndarray:
    """REFERENCES.md's rule: jump when falling and within ``margin`` px above the gap bottom."""
    f = np.asarray(features)
    return (f[..., 0] < 0) & (f[..., 1] - f[..., 3] < margin)


def random_jumps(rng: np.random.Generator, shape=(), p: float = 0.1) -> np.ndarray:
    """Jump on a fraction ``p`` of ticks, independently (the original's random baseline)."""
    return rng.random(shape) < p
