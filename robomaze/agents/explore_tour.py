"""`frontier-tour`: cost-utility over an ordered tour of the frontier clusters (issue 17).

The one-step explorers of `robomaze.agents.explore` score each frontier on its own: a
nearest-first robot finishes the room it is in, a gain-first one leaves it half seen, and
neither can price the trip back that leaving costs. This explorer plans the *order* of the
clusters, as the global level of TARE (Cao et al., RSS 2021) and the TSP goal selection of
Kulich et al. (ICRA 2011) and Zhu et al. (2015) do: it orders every candidate cluster into
one open tour from the robot and drives to the first of them; the next decision plans the
tour again on the map that trip produced.

The tour's cost is the lecture's cost-utility trade-off spread over the whole tour:

    J(tour) = lam * L(tour) + sum_i w_i * t_i

L is the tour's path length (m), t_i the path driven before cluster i is reached and w_i the
cluster's utility: by default its size (frontier cells, Yamauchi's and the env's measure),
or its expected gain (bits, the ray cast of `InformationGain`). The second term is the area
*above* the utility-vs-path curve the tour would draw, so minimising J brings the big
clusters forward (a weighted minimum-latency tour, the "traveling repairman"); lam weighs
plain length (weight "none": the shortest open tour, the TSP of Kulich et al.). Both terms
add up edge by edge (an edge of length d driven while a set S is still unvisited costs
d * (lam + w(S))), so Held and Karp's subset dynamic programme solves it exactly; the
``max_nodes`` nearest clusters go into the tour when there are more.

The setting (size, lam 0) was chosen on 12 office training maps among the gain weight (lam 0,
10, 100 bits), the size weight (lam 0, 200) and length alone (scripts/explore_tour_tune.py,
envs/explore/tour_tune.json); a wall-completion prior that set aside clusters facing only
half-hit wall was tried there too and changed the choice on 1 map of 12, so it was dropped.
On the test maps (envs/explore, 5 seeds x 20 maps) its T90 is 0.93x nearest-frontier's on
offices, short of the issue's 0.85, and 0.72x on caves.

Path lengths between clusters are Dijkstra's on the robot's map (known free cells), like the
env's robot-to-cluster costs. Only the belief is read, never the true map.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from robomaze.agents.explore import _Explorer
from robomaze.explore import L_FREE
from robomaze.explore import kernels as K

MAX_NODES = 12  # Held-Karp: 2^12 x 12 x 12 ~ 0.6 M steps per decision
WEIGHTS = ("size", "gain", "none")


@nb.njit(cache=True)
def _held_karp(d0, d, w, lam):
    """Exact minimiser of sum over the tour's edges of length * (lam + weight still unvisited):
    an open tour from a start (``d0[j]``: start to node j) through every node once. Returns the
    order (node indices) and its cost."""
    n = d0.shape[0]
    full = (1 << n) - 1
    rem = np.empty(1 << n)  # weight not yet visited once the set s is visited
    total = w.sum()
    for s in range(1 << n):
        acc = 0.0
        for i in range(n):
            if s & (1 << i):
                acc += w[i]
        rem[s] = total - acc
    cost = np.full((1 << n, n), np.inf)
    back = np.full((1 << n, n), -1, np.int64)
    for j in range(n):
        cost[1 << j, j] = d0[j] * (lam + total)
    for s in range(1, 1 << n):
        for i in range(n):
            c = cost[s, i]
            if not (s & (1 << i)) or c == np.inf:
                continue
            f = lam + rem[s]
            for j in range(n):
                if s & (1 << j):
                    continue
                t = s | (1 << j)
                v = c + d[i, j] * f
                if v < cost[t, j]:
                    cost[t, j] = v
                    back[t, j] = i
    last = 0
    for j in range(1, n):
        if cost[full, j] < cost[full, last]:
            last = j
    best = cost[full, last]
    order = np.empty(n, np.int64)
    s, j = full, last
    for k in range(n - 1, -1, -1):
        order[k] = j
        i = back[s, j]
        s &= ~(1 << j)
        j = i
    return order, best


def tour_cost(order, d0, d, w, lam) -> float:
    """J of one order (the objective `_held_karp` minimises), for tests and diagnostics."""
    rem = float(np.sum(w))
    total, here = 0.0, None
    for j in order:
        step = d0[j] if here is None else d[here, j]
        total += step * (lam + rem)
        rem -= w[j]
        here = j
    return total


def best_tour(d0, d, w, lam):
    """The order of the nodes minimising J (exact) and its cost."""
    d0 = np.ascontiguousarray(d0, np.float64)
    d = np.ascontiguousarray(d, np.float64)
    w = np.ascontiguousarray(w, np.float64)
    if d0.ndim != 1 or d.shape != (d0.size, d0.size) or w.shape != d0.shape:
        raise ValueError(f"need d0 (n,), d (n, n), w (n,), got {d0.shape}, {d.shape}, {w.shape}")
    if d0.size == 0:
        raise ValueError("a tour needs at least one node")
    if d0.size > 20:
        raise ValueError(f"the exact tour takes at most 20 nodes, got {d0.size}")
    if not lam >= 0 or (w < 0).any():
        raise ValueError(f"lam and the weights must be >= 0, got lam={lam!r}")
    order, cost = _held_karp(d0, d, w, float(lam))
    return order, float(cost)


class FrontierTour(_Explorer):
    """Drive to the first cluster of the tour minimising ``lam`` x length + the weighted arrival
    path (module docstring). ``weight``: "size" (default: each cluster's frontier cells, the
    env's candidate size), "gain" (the ray-cast expected gain in bits, as `InformationGain`)
    or "none" (the shortest open tour). ``lam`` is in units of the weight; the default 0 and
    the weight were chosen on training maps (scripts/explore_tour_tune.py)."""

    def __init__(self, *, lam: float = 0.0, weight: str = "size", max_nodes: int = MAX_NODES, **kw):
        super().__init__(**kw)
        if weight not in WEIGHTS:
            raise ValueError(f"weight must be one of {WEIGHTS}, got {weight!r}")
        if not lam >= 0:
            raise ValueError(f"lam must be >= 0, got {lam!r}")
        if weight == "none" and lam == 0:
            raise ValueError("weight 'none' needs lam > 0 (the tour's length is then all it weighs)")
        if isinstance(max_nodes, bool) or not isinstance(max_nodes, (int, np.integer)) or not 1 <= max_nodes <= 20:
            raise ValueError(f"max_nodes must be an integer in [1, 20], got {max_nodes!r}")
        self.lam, self.weight, self.max_nodes = float(lam), weight, int(max_nodes)

    def pick(self, obs, info, idx):
        d0 = obs["candidates"][idx, 2].astype(float)
        if idx.size == 1:
            return 0
        keep = np.sort(np.argsort(d0, kind="stable")[:self.max_nodes])  # the nearest clusters make the tour
        if self.weight == "size":
            w = obs["candidates"][idx[keep], 3].astype(float)
        elif self.weight == "gain":
            w = self.gains(info, idx[keep])
        else:
            w = np.zeros(keep.size)
        cell = float(info["cell_size"])
        free = info["belief"] < L_FREE
        cells = info["targets"][idx[keep]]
        d = np.empty((keep.size, keep.size))
        for a, (r, c) in enumerate(cells):
            dist, _ = K.dijkstra(free, int(r), int(c))
            d[a] = dist[cells[:, 0], cells[:, 1]] * cell
        d = np.minimum(d, d.T)  # one path both ways (the same grid rules); guards float ties
        d[~np.isfinite(d)] = 1e4  # cut off from one another on the known map (never from the robot)
        order, _ = best_tour(d0[keep], d, w, self.lam)
        return int(keep[order[0]])


def run_frontier_tour(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    from robomaze.agents.explore import DEFAULT_MAPS, ENV_ID, evaluate, summarise
    from robomaze.explore import KINDS

    if env_id != ENV_ID:
        raise ValueError(f"frontier-tour runs on {ENV_ID}, got {env_id!r}")
    n_maps, kinds = int(hp.pop("n_maps", DEFAULT_MAPS)), tuple(hp.pop("kinds", KINDS))
    rows = evaluate(lambda: FrontierTour(**hp), seed=seed, kinds=kinds, n_maps=n_maps)
    return {"metrics": summarise(rows), "budget": 0, "budget_unit": "no training"}


def make_policy(env, agent_name: str, *, seed: int = 0, budget: int | None = None, **hp):
    """Policy hook for videos."""
    return FrontierTour(**hp)


__all__ = ["FrontierTour", "best_tour", "tour_cost", "run_frontier_tour", "make_policy", "MAX_NODES", "WEIGHTS"]
