"""Aggregate statistics over seeds, after rliable (Agarwal et al. 2021).

Implemented with NumPy/SciPy (rliable pulls in a plotting stack, and its
``arch`` dependency does not import with pandas 3): the
interquartile mean, percentile confidence intervals from a *stratified*
bootstrap (resample runs within each env, never across), probability of
improvement and performance profiles. tests/test_leaderboard.py checks them
against rliable 1.2.0's own functions on fixed data of several envs
(tests/data/rliable_reference.json, made by tests/data/make_rliable_reference.py).
"""

from __future__ import annotations

import numpy as np
from scipy import stats as _st


def iqm(x) -> float:
    """Interquartile mean: the mean of the middle 50 % of the runs (25 % trimmed each side)."""
    x = np.asarray(x, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("iqm of no values")
    return float(_st.trim_mean(x, 0.25))


def stratified_bootstrap_ci(strata: list, statistic=iqm, *, reps: int = 2000, alpha: float = 0.05,
                            seed: int = 0) -> tuple[float, float, float]:
    """(point, low, high): ``statistic`` of all runs pooled, and its percentile CI.

    ``strata`` is a list of 1-D arrays (one per env, the runs over seeds); each
    bootstrap sample resamples every stratum with replacement to its own size.
    """
    arrays = [np.asarray(s, dtype=float).ravel() for s in strata]
    if not arrays or any(a.size == 0 for a in arrays):
        raise ValueError("every stratum needs at least one run")
    rng = np.random.default_rng(seed)
    point = statistic(np.concatenate(arrays))
    if statistic is iqm:
        # All replicates at once: (reps, runs) resampled within each stratum, trimmed per row.
        sample = np.concatenate([a[rng.integers(a.size, size=(reps, a.size))] for a in arrays], axis=1)
        samples = _st.trim_mean(sample, 0.25, axis=1)
    else:
        samples = np.empty(reps)
        for i in range(reps):
            samples[i] = statistic(np.concatenate([a[rng.integers(a.size, size=a.size)] for a in arrays]))
    lo, hi = np.quantile(samples, [alpha / 2, 1 - alpha / 2])
    return float(point), float(lo), float(hi)


def probability_of_improvement(x_by_env: list, y_by_env: list) -> float:
    """P(X > Y): per env, the Mann-Whitney probability that a run of X beats a run of Y
    (ties count half), averaged over envs."""
    if len(x_by_env) != len(y_by_env) or not x_by_env:
        raise ValueError("need the same, non-empty list of envs for both agents")
    probs = []
    for x, y in zip(x_by_env, y_by_env):
        x = np.asarray(x, float).ravel()[:, None]
        y = np.asarray(y, float).ravel()[None, :]
        probs.append(float(((x > y) + 0.5 * (x == y)).mean()))
    return float(np.mean(probs))


def normalise(scores, random_level: float, reference_level: float) -> np.ndarray:
    """Scores on the env's fixed scale: ``random_level`` -> 0, ``reference_level`` -> 1.

    Not clipped: a run beating the reference scores above 1, one below random
    below 0. A lower-is-better metric works the same way (its reference is
    below its random level)."""
    if reference_level == random_level:
        raise ValueError(f"the reference level equals the random level ({random_level}): no scale")
    return (np.asarray(scores, float) - random_level) / (reference_level - random_level)


def performance_profile(normalised_runs, taus) -> np.ndarray:
    """Fraction of runs whose normalised score exceeds each threshold tau."""
    x = np.asarray(normalised_runs, float).ravel()
    return np.array([(x > t).mean() for t in np.asarray(taus, float)])
