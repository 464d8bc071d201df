"""Why walking blind jams the room's 0.8 m door (issue 15, second pass): probes
of the agent-neutral world, not agents of the benchmark (nothing here is ranked).

    python scripts/crowd_door_probe.py [--seeds 3]

Printed per crowd size (18 and 90 in the room, 700 decisions, the same starts):

* the share of walkers' moves whose achieved displacement points *against* the
  intended move (a frictionless disc driven one way never slides back; 0 since
  the slide fix of this pass, 5.7 % for greedy at 90 agents at commit fa55799);
* the share of agents out for greedy (walk to the door, ignore everyone);
* greedy that *stops* while someone is within ``gap`` m ahead (a +-60 degree cone):
  queueing by observation, agent-side;
* a probe that turns a walker that did not move round by 180 degrees with
  probability ``p`` per decision (it writes the heading directly, which no
  action can do; it only asks whether a retreat breaks the jam).

Each line: mean over the seeds and the per-seed values.
"""

from __future__ import annotations

import argparse

import numpy as np

from robomaze.crowd.geometry import room
from robomaze.crowd.world import CrowdWorld, greedy_from_obs


def _polite(obs, k, gap, cone=np.pi / 3):
    a = greedy_from_obs(obs)
    for q in range(k):
        x, y = obs[:, 10 + 4 * q], obs[:, 11 + 4 * q]
        prox = np.hypot(x, y)  # 1 - surface gap / sensing (3 m)
        near = prox > 1 - gap / 3.0
        a[near & (x > np.cos(cone) * np.maximum(prox, 1e-12))] = 1
    return a


def run(n, seed, policy, arg=None):
    sc = room()
    w = CrowdWorld(sc, n)
    w.reset(np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 7)
    back = moves = 0
    for t in range(sc.decisions):
        obs = w.observe()
        a = _polite(obs, w.k, arg) if policy == "polite" else greedy_from_obs(obs)
        if policy == "u-turn" and t:
            stuck = w.active & (np.hypot(*w.vel.T) < 0.05) & (w.speed > 0)
            flip = stuck & (rng.random(n) < arg)
            w.heading[flip] += np.pi
            a[flip] = 4
        before = w.active.copy()
        w.step(a)
        m = before & w.active
        intent = np.stack([np.cos(w.heading), np.sin(w.heading)], 1) * w.speed[:, None]
        back += int(((w.vel[m] * intent[m]).sum(1) < -1e-9).sum())
        moves += int(m.sum())
        if not w.active.any():
            break
    return float((~w.active).mean()), back / max(moves, 1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    seeds = range(args.seeds)
    rows = [("greedy", None), ("polite", 0.2), ("polite", 0.5), ("u-turn", 0.05), ("u-turn", 0.2)]
    for n in (18, 90):
        for pol, arg in rows:
            res = [run(n, s, pol, arg) for s in seeds]
            out = [r[0] for r in res]
            label = pol if arg is None else f"{pol} ({'gap' if pol == 'polite' else 'p'} {arg})"
            print(f"room {n:3d} agents  {label:18s} out {np.mean(out):.3f} {[round(o, 3) for o in out]}  "
                  f"backward moves {np.mean([r[1] for r in res]):.4f}")


if __name__ == "__main__":
    main()
