"""Choosing frontier-tour's setting on *training* maps (issue 17), never on the page's test maps.

    python scripts/explore_tour_tune.py [--office 12] [--cave 6] [--variants ...]

Map seeds 100 + i (far below robomaze.agents.explore.TEST_MAP_SEED), reset seed = map seed, as
scripts/explore_office_diag.py does. T90 is on the run past the stop (run_past_stop=True), as
on the page. Prints each variant's mean T90 and the ratio of means to nearest-frontier's, per
kind, and keeps them in envs/explore/tour_tune.json (the page reads it; TOUR_TUNE_OUT writes
elsewhere).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.environ.get("TOUR_TUNE_OUT") or os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "envs", "explore", "tour_tune.json")
# every variant tried: the one-step explorers, the shortest open tour ("none"), and the gain- and
# size-weighted latency tours over a range of lam (the weight's units per metre of tour)
VARIANTS = ("nearest-frontier", "cost-utility", "tour:none:1", "tour:gain:0", "tour:gain:10", "tour:gain:100",
            "tour:size:0", "tour:size:200")


def make(v):
    """``tour:WEIGHT:LAM`` is FrontierTour(weight=WEIGHT, lam=LAM); other names are the catalog's explorers."""
    from robomaze.agents import explore as E
    from robomaze.agents.explore_tour import FrontierTour

    if v in E.EXPLORERS:
        return E.EXPLORERS[v]()
    try:
        _, weight, lam = v.split(":")
        return FrontierTour(weight=weight, lam=float(lam))
    except ValueError as e:
        raise SystemExit(f"bad variant {v!r}: {e}") from None


def main(argv=None):
    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents import explore as E
    from robomaze.explore.metrics import path_to

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--office", type=int, default=12)
    p.add_argument("--cave", type=int, default=6)
    p.add_argument("--variants", nargs="+", default=list(VARIANTS))
    args = p.parse_args(argv)
    variants = ["nearest-frontier"] + [v for v in args.variants if v != "nearest-frontier"]
    res = {}
    t0 = time.process_time()
    for kind, n in (("office", args.office), ("cave", args.cave)):
        t90 = {v: [] for v in variants}
        for i in range(n):
            m = 100 + i
            for v in variants:
                env = gym.make("robomaze/Explore-v0", map_kind=kind, run_past_stop=True)
                r = E.run_episode(make(v), env, seed=m, map_seed=m, keep_curve=True)
                t = path_to(np.asarray(r["curve"]["path_m"]), np.asarray(r["curve"]["coverage"]), 0.9)
                t90[v].append(np.nan if t is None else t)
                env.close()
            print(kind, m, {v: round(a[-1], 1) for v, a in t90.items()}, flush=True)
        nf = np.nanmean(t90["nearest-frontier"])
        res[kind] = {"maps": n, "rows": {v: {"t90_m": round(float(np.nanmean(a)), 1),
                                             "ratio": round(float(np.nanmean(a) / nf), 3)} for v, a in t90.items()}}
        for v, r in res[kind]["rows"].items():
            print(f"  {kind:6s} {v:18s} T90 {r['t90_m']:6.1f} m   ratio {r['ratio']:.3f}", flush=True)
    res["cpu_s"] = round(time.process_time() - t0, 1)
    res["load"] = round(os.getloadavg()[0], 1)
    with open(OUT, "w") as fh:
        json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
