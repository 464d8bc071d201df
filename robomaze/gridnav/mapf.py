"""Multi-robot planners on the static map: prioritised planning (HCA*) and CBS.

Both plan in space-time with unit steps and waits, under robomaze's multi-robot
rules (`GridWorld` with ``leave_at_goal``): two robots may not share a cell at a
time step nor swap cells; a robot may follow another into the cell it leaves; a
robot leaves the grid on reaching its goal (so nothing is reserved after its
arrival). Paths are flat cells at t = 0, 1, ..., arrival.

* `prioritised` -- Silver's HCA* (2005): robots in index order, each by
  space-time A* (true-distance heuristic) around the reservations of those
  before it. A robot that finds no path within the horizon stays at its start
  (reserved for the whole horizon). It is centralised: every robot reads the
  common reservation table.
* `cbs` -- Conflict-Based Search (Sharon et al. 2015): best-first over
  constraint trees by sum of costs; the low level is the same space-time A* with
  the agent's own constraints. Optimal when it finishes; it gives up after
  ``max_nodes`` tree nodes or ``time_limit_s`` seconds (None returned).

rt-lacam (PyPI) was the issue's first choice for the centralised reference: its
0.2.1 sdist needs a Zig compiler to build, which this machine cannot fetch, so
CBS is hand-written here.
"""

from __future__ import annotations

import heapq
import time

import numpy as np

from robomaze.gridnav.search import OPPOSITE, bfs_flat, move_index, st_astar_flat


class SpaceTime:
    """Shared buffers for space-time A* on one map with horizon ``T``."""

    def __init__(self, static: np.ndarray, T: int):
        self.H, self.W = static.shape
        self.N = self.H * self.W
        self.T = int(T)
        self.blocked = np.ascontiguousarray(static.ravel().astype(np.uint8))
        self._h: dict[int, np.ndarray] = {}
        self.out = np.empty(self.T + 1, np.int64)

    def hdist(self, g: int) -> np.ndarray:
        h = self._h.get(g)
        if h is None:
            h = np.empty(self.N, np.int64)
            bfs_flat(self.blocked, self.H, self.W, int(g), h)
            self._h[g] = h
        return h

    def plan(self, s: int, g: int, vres: np.ndarray, eres: np.ndarray) -> np.ndarray | None:
        n = st_astar_flat(self.blocked, self.H, self.W, int(s), int(g), vres, eres, self.T, self.hdist(g),
                          self.out, True)
        return None if n < 0 else self.out[:n].copy()

    def empty(self):
        return np.zeros((self.T + 1, self.N), np.uint8), np.zeros((self.T + 1, self.N, 5), np.uint8)


def reserve(vres: np.ndarray, eres: np.ndarray, path: np.ndarray, W: int) -> None:
    t = np.arange(path.size)
    vres[t, path] = 1
    for k in range(path.size - 1):
        a, b = int(path[k]), int(path[k + 1])
        if a != b:
            eres[k, b, OPPOSITE[move_index(a, b, W)]] = 1


def prioritised(static: np.ndarray, starts, goals, T: int, order=None, restarts: int = 5
                ) -> tuple[list[np.ndarray], np.ndarray]:
    """HCA*: (paths, failed mask). A failed robot's path is its start alone; while some fail,
    up to ``restarts`` more rounds plan the failed robots first (prioritised planning with
    restarts), keeping the round with the fewest failures."""
    order = list(range(len(starts))) if order is None else list(order)
    best = None
    for _ in range(restarts + 1):
        paths, failed = _prioritised_once(static, starts, goals, T, order)
        if best is None or failed.sum() < best[1].sum():
            best = (paths, failed)
        if not failed.any():
            break
        order = [i for i in order if failed[i]] + [i for i in order if not failed[i]]
    return best


def _prioritised_once(static, starts, goals, T, order):
    st = SpaceTime(static, T)
    vres, eres = st.empty()
    R = len(starts)
    paths: list = [None] * R
    failed = np.zeros(R, bool)
    for i in order:
        p = st.plan(starts[i], goals[i], vres, eres)
        if p is None:
            failed[i] = True
            p = np.array([starts[i]], np.int64)
            vres[:, starts[i]] = 1
        else:
            reserve(vres, eres, p, st.W)
        paths[i] = p
    return paths, failed


def first_conflict(paths: list[np.ndarray]):
    """The earliest (t, kind, i, j, cell(s)) conflict between paths (robots vanish at arrival)."""
    R = len(paths)
    T = max(p.size for p in paths)
    P = np.full((R, T), -1, np.int64)
    for i, p in enumerate(paths):
        P[i, :p.size] = p
    for t in range(T):
        col = P[:, t]
        alive = np.flatnonzero(col >= 0)
        cells = col[alive]
        order = np.argsort(cells, kind="stable")
        sc = cells[order]
        dup = np.flatnonzero(sc[1:] == sc[:-1])
        if dup.size:
            k = dup[0]
            return t, "v", int(alive[order[k]]), int(alive[order[k + 1]]), int(sc[k])
        if t + 1 < T:
            nxt = P[alive, t + 1]
            moving = (nxt >= 0) & (nxt != cells)
            edges = {}
            for i, a, b in zip(alive[moving], cells[moving], nxt[moving]):
                j = edges.get((int(b), int(a)))
                if j is not None:
                    return t, "e", int(j), int(i), (int(b), int(a))
                edges[(int(a), int(b))] = int(i)
    return None


def cbs(static: np.ndarray, starts, goals, T: int, *, max_nodes: int = 2000,
        time_limit_s: float | None = 30.0) -> list[np.ndarray] | None:
    st = SpaceTime(static, T)
    W = st.W
    R = len(starts)
    t0 = time.perf_counter()

    def low(i, cons):
        vres, eres = st.empty()
        for c in cons:
            if c[0] == "v":
                vres[c[1], c[2]] = 1
            else:
                eres[c[1], c[2], c[3]] = 1
        return st.plan(starts[i], goals[i], vres, eres)

    root_paths = []
    for i in range(R):
        p = low(i, [])
        if p is None:
            return None
        root_paths.append(p)
    counter = 0
    heap = [(sum(p.size - 1 for p in root_paths), counter, {}, root_paths)]
    nodes = 0
    while heap:
        cost, _, cons, paths = heapq.heappop(heap)
        conflict = first_conflict(paths)
        if conflict is None:
            return paths
        nodes += 1
        if nodes >= max_nodes or (time_limit_s is not None and time.perf_counter() - t0 > time_limit_s):
            return None
        t, kind, i, j, where = conflict
        for agent, other in ((i, j), (j, i)):
            if kind == "v":
                c = ("v", t, where)
            else:
                a, b = where if agent == i else (where[1], where[0])
                # agent moves a -> b at t: forbid that move
                c = ("e", t, a, move_index(a, b, W))
            new = dict(cons)
            new[agent] = list(cons.get(agent, [])) + [c]
            p = low(agent, new[agent])
            if p is None:
                continue
            np_ = list(paths)
            np_[agent] = p
            counter += 1
            heapq.heappush(heap, (sum(q.size - 1 for q in np_), counter, new, np_))
    return None


def validate(static: np.ndarray, starts, goals, paths: list[np.ndarray]) -> None:
    """Raise AssertionError unless every path is a valid unit-step walk from its start to its goal
    on free cells and no two conflict."""
    H, W = static.shape
    free = ~static.ravel()
    for i, p in enumerate(paths):
        assert p[0] == starts[i] and p[-1] == goals[i], f"robot {i}: wrong endpoints"
        assert free[p].all(), f"robot {i}: path through an obstacle"
        for a, b in zip(p[:-1], p[1:]):
            assert abs(a // W - b // W) + abs(a % W - b % W) <= 1, f"robot {i}: jump {a}->{b}"
    assert first_conflict(paths) is None, f"conflict {first_conflict(paths)}"
