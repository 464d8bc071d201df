"""Writes rliable_reference.json: rliable 1.2.0's IQM, stratified-bootstrap CI,
probability of improvement and performance profile on fixed scores of three
agents on four envs, for tests/test_leaderboard.py to check robomaze.bench.stats
against.

rliable is not a test dependency: its ``arch`` dependency (7.2) does not import
with pandas 3. This was run once in a separate venv:

    python -m venv --system-site-packages /tmp/rl && /tmp/rl/bin/pip install rliable "pandas<3"
    /tmp/rl/bin/python tests/data/make_rliable_reference.py
"""

import json
import os

import numpy as np
import rliable
from rliable import library as rly
from rliable import metrics

REPS = 50_000


def main():
    rng = np.random.default_rng(2026)
    # (runs x envs): 5 seeds on 4 envs, envs on different scales, one outlier run.
    scores = {
        "a": np.round(rng.normal([0.9, 0.5, 0.2, 0.7], [0.05, 0.2, 0.1, 0.1], size=(5, 4)), 4),
        "b": np.round(rng.normal([0.8, 0.6, 0.1, 0.4], [0.1, 0.1, 0.05, 0.3], size=(5, 4)), 4),
        "c": np.round(rng.uniform(0.0, 1.0, size=(5, 4)), 4),
    }
    scores["c"][2, 1] = 3.0
    iqm = lambda x: np.array([metrics.aggregate_iqm(x)])  # noqa: E731
    point, ci = rly.get_interval_estimates(scores, iqm, reps=REPS, random_state=np.random.RandomState(0))
    taus = np.linspace(0.0, 1.0, 11)
    profiles, _ = rly.create_performance_profile(scores, taus, reps=200)
    poi = {f"{x}>{y}": float(metrics.probability_of_improvement(scores[x], scores[y]))
           for x in scores for y in scores if x != y}
    out = {"rliable_version": rliable.__version__ if hasattr(rliable, "__version__") else "1.2.0",
           "reps": REPS, "scores": {k: v.tolist() for k, v in scores.items()},
           "iqm": {k: float(v[0]) for k, v in point.items()},
           "ci": {k: [float(v[0, 0]), float(v[1, 0])] for k, v in ci.items()},
           "taus": taus.tolist(), "profile": {k: v.tolist() for k, v in profiles.items()}, "poi": poi}
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "rliable_reference.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
