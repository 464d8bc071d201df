"""The scan update of `kernels.integrate_scan` in plain NumPy: the speed baseline of
scripts/bench_explore.py and the cross-check of the numba kernel in the tests."""

from __future__ import annotations

import numpy as np


def _entropy(l):
    p = 1.0 / (1.0 + np.exp(-l))
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -(p * np.log(p) + (1 - p) * np.log1p(-p))
    return np.nan_to_num(h)


def integrate_scan_numpy(logodds, x, y, angles, ranges, z_max, cell, l_free, l_occ, l_min, l_max):
    """Same cells, same deltas, same once-per-scan clamp as the kernel; returns the entropy change.
    (The kernel also keeps a per-cell entropy grid; this baseline recomputes the touched cells'.)"""
    n_r, n_c = logodds.shape
    ds = cell / 4.0
    free_idx, occ_idx = [], []
    for a, z in zip(angles, ranges):
        ca, sa = np.cos(a), np.sin(a)
        er, ec = int((y + z * sa) / cell), int((x + z * ca) / cell)
        t = np.arange(int(z / ds)) * ds
        c = ((x + t * ca) / cell).astype(np.int64)
        r = ((y + t * sa) / cell).astype(np.int64)
        inside = (r >= 0) & (c >= 0) & (r < n_r) & (c < n_c)
        if not inside.all():
            stop = int(np.argmin(inside))
            r, c = r[:stop], c[:stop]
        idx = r * n_c + c
        if idx.size:
            keep = np.ones(idx.size, bool)
            keep[1:] = idx[1:] != idx[:-1]
            keep &= idx != er * n_c + ec
            free_idx.append(idx[keep])
        if z < z_max and 0 <= er < n_r and 0 <= ec < n_c:
            occ_idx.append(np.array([er * n_c + ec]))
    flat = logodds.reshape(-1)
    fi = np.concatenate(free_idx) if free_idx else np.zeros(0, np.int64)
    oi = np.concatenate(occ_idx) if occ_idx else np.zeros(0, np.int64)
    delta = np.zeros_like(flat)
    np.add.at(delta, fi, l_free)
    np.add.at(delta, oi, l_occ)
    touched = np.unique(np.concatenate([fi, oi]))
    old = flat[touched]
    new = np.clip(old + delta[touched], l_min, l_max)
    flat[touched] = new
    return float((_entropy(new) - _entropy(old)).sum())
