"""The paper's re-planning baselines, as robots that see what a learner sees.

Each planner knows the static map, its cell and its goal (as G2RL's global guidance
does) and, each step, the moving obstacles and other robots inside its view (the
latest frame of the observation). None is told where an obstacle will go.

* `AStarFollower` (``astar``): plans once on the static map and follows the
  path, waiting whenever its next cell holds something.
* `GlobalReplanner` (``global-replan``): when the next cell is blocked, A* again
  from the current cell to the goal with every obstacle in view as static.
* `LocalReplanner` (``local-replan``): when the next cell is blocked, A* inside
  the view (obstacles in view as static) to the farthest remaining global-path
  cell in view it can reach, then back on the global path.
* `DStarLite` (``dstar-lite``): D* Lite (Koenig & Likhachev 2002) from the goal on
  the static map; obstacles seen in view raise their cells' cost to infinity and
  free cells seen again lower it back; every step moves to the best neighbour.
"""

from __future__ import annotations

import heapq

import numpy as np

from robomaze.gridnav.search import astar_flat, move_index

INF = float("inf")


def seen_blocked(obs_frame: np.ndarray, pos: int, H: int, W: int) -> np.ndarray:
    """Flat cells holding a moving obstacle or another robot in the view ``obs_frame`` (4, F, F)."""
    F = obs_frame.shape[-1]
    h = F // 2
    rr, cc = np.nonzero((obs_frame[1] > 0) | (obs_frame[2] > 0))
    r = rr + pos // W - h
    c = cc + pos % W - h
    return r * W + c


class _Follower:
    def __init__(self, static: np.ndarray, start: int, goal: int, path: np.ndarray):
        self.H, self.W = static.shape
        self.static = np.ascontiguousarray(static.ravel().astype(np.uint8))
        self.goal = int(goal)
        self.plan = [int(v) for v in path]
        self.k = 0  # index of the robot's cell in the plan
        self.replans = 0

    def _sync(self, pos: int) -> bool:
        """Advance ``k`` to the robot's cell; False when the robot is off its plan."""
        if self.plan[self.k] == pos:
            return True
        if self.k + 1 < len(self.plan) and self.plan[self.k + 1] == pos:
            self.k += 1
            return True
        return False

    def _astar(self, blocked_extra, s, g, blocked=None) -> list[int] | None:
        grid = self.static.copy() if blocked is None else blocked
        if blocked_extra is not None and len(blocked_extra):
            grid[blocked_extra] = 1
        grid[s] = 0
        out = np.empty(self.H * self.W, np.int64)
        n = astar_flat(grid, self.H, self.W, s, g, out)
        return None if n < 0 else out[:n].tolist()

    def _move_to(self, pos: int, nxt: int) -> int:
        return move_index(pos, nxt, self.W)


class AStarFollower(_Follower):
    def act(self, frame: np.ndarray, pos: int) -> int:
        if pos == self.goal or not self._sync(pos):
            return 0
        nxt = self.plan[self.k + 1]
        if nxt in set(seen_blocked(frame, pos, self.H, self.W).tolist()):
            return 0
        return self._move_to(pos, nxt)


class GlobalReplanner(_Follower):
    def act(self, frame: np.ndarray, pos: int) -> int:
        if pos == self.goal:
            return 0
        if not self._sync(pos):
            self.plan, self.k = [pos], 0
        seen = seen_blocked(frame, pos, self.H, self.W)
        nxt = self.plan[self.k + 1] if self.k + 1 < len(self.plan) else None
        if nxt is None or nxt in set(seen.tolist()):
            self.replans += 1
            p = self._astar(seen, pos, self.goal)
            if p is None or len(p) < 2:
                self.plan, self.k = [pos], 0
                return 0
            self.plan, self.k = p, 0
            nxt = p[1]
        return self._move_to(pos, nxt)


class LocalReplanner(_Follower):
    def __init__(self, static, start, goal, path, fov: int = 15):
        super().__init__(static, start, goal, path)
        self.guide = [int(v) for v in path]
        self.gidx = {c: i for i, c in enumerate(self.guide)}
        self.fov = int(fov)

    def act(self, frame: np.ndarray, pos: int) -> int:
        if pos == self.goal:
            return 0
        if not self._sync(pos):
            self.plan, self.k = [pos], 0
        seen = seen_blocked(frame, pos, self.H, self.W)
        nxt = self.plan[self.k + 1] if self.k + 1 < len(self.plan) else None
        if nxt is not None and nxt not in set(seen.tolist()):
            return self._move_to(pos, nxt)
        self.replans += 1
        # local A* inside the view to the farthest guidance cell in view
        h = self.fov // 2
        pr, pc = pos // self.W, pos % self.W
        grid = np.ones(self.H * self.W, np.uint8)
        r0, r1 = max(0, pr - h), min(self.H, pr + h + 1)
        c0, c1 = max(0, pc - h), min(self.W, pc + h + 1)
        view = self.static.reshape(self.H, self.W)[r0:r1, c0:c1]
        grid.reshape(self.H, self.W)[r0:r1, c0:c1] = view
        grid[seen] = 1
        grid[pos] = 0
        here = self.gidx.get(pos, -1)
        cands = [i for i in range(len(self.guide) - 1, here, -1)
                 if r0 <= self.guide[i] // self.W < r1 and c0 <= self.guide[i] % self.W < c1
                 and not grid[self.guide[i]]]
        out = np.empty(self.H * self.W, np.int64)
        for i in cands[:8]:  # the farthest few; nearer ones only if those are cut off
            n = astar_flat(grid, self.H, self.W, pos, self.guide[i], out)
            if n >= 2:
                self.plan = out[:n].tolist() + self.guide[i + 1:]
                self.k = 0
                return self._move_to(pos, self.plan[1])
        self.plan, self.k = [pos], 0
        return 0


class DStarLite:
    """D* Lite on the 4-connected grid, unit costs, searching from the goal (so that the
    robot's moves only change the heuristic's key modifier ``km``)."""

    def __init__(self, static: np.ndarray, start: int, goal: int, path=None):
        self.H, self.W = static.shape
        self.N = self.H * self.W
        self.blocked = static.ravel().astype(bool).copy()
        self.goal, self.last = int(goal), int(start)
        self.g = np.full(self.N, INF)
        self.rhs = np.full(self.N, INF)
        self.rhs[self.goal] = 0.0
        self.km = 0.0
        self.heap: list = []
        self.start = int(start)
        heapq.heappush(self.heap, (self._h(self.goal), 0.0, self.goal))
        self.seen_now: set[int] = set()
        self.replans = 0
        self._compute()

    def _h(self, s: int) -> float:
        return abs(s // self.W - self.start // self.W) + abs(s % self.W - self.start % self.W)

    def _key(self, s: int):
        m = min(self.g[s], self.rhs[s])
        return (m + self._h(s) + self.km, m)

    def _nbrs(self, s: int):
        r, c = divmod(s, self.W)
        if r > 0:
            yield s - self.W
        if r < self.H - 1:
            yield s + self.W
        if c > 0:
            yield s - 1
        if c < self.W - 1:
            yield s + 1

    def _cost(self, a: int, b: int) -> float:
        return INF if self.blocked[a] or self.blocked[b] else 1.0

    def _update(self, u: int) -> None:
        if u != self.goal:
            best = INF
            for v in self._nbrs(u):
                c = self._cost(u, v) + self.g[v]
                if c < best:
                    best = c
            self.rhs[u] = best
        if self.g[u] != self.rhs[u]:
            k = self._key(u)
            heapq.heappush(self.heap, (k[0], k[1], u))

    def _compute(self, limit: int = 200_000) -> None:
        heap, n = self.heap, 0
        while heap and n < limit:
            k0, k1, u = heap[0]
            ks = self._key(self.start)
            if (k0, k1) >= ks and self.rhs[self.start] == self.g[self.start]:
                break
            heapq.heappop(heap)
            ku = self._key(u)
            if self.g[u] == self.rhs[u]:
                continue  # stale entry
            if (k0, k1) < ku:
                heapq.heappush(heap, (ku[0], ku[1], u))
            elif self.g[u] > self.rhs[u]:
                self.g[u] = self.rhs[u]
                for v in self._nbrs(u):
                    self._update(v)
            else:
                self.g[u] = INF
                self._update(u)
                for v in self._nbrs(u):
                    self._update(v)
            n += 1

    def act(self, frame: np.ndarray, pos: int) -> int:
        if pos == self.goal:
            return 0
        self.start = int(pos)
        seen = set(seen_blocked(frame, pos, self.H, self.W).tolist())
        changed = (seen - self.seen_now) | (self.seen_now - seen)
        if changed:
            self.km += abs(self.last // self.W - pos // self.W) + abs(self.last % self.W - pos % self.W)
            self.last = pos
            for s in changed:
                self.blocked[s] = s in seen
            self.blocked[pos] = False
            for s in changed:
                self._update(s)
                for v in self._nbrs(s):
                    self._update(v)
            self.seen_now = seen
            self.replans += 1
            self._compute()
        best, nxt = INF, None
        for v in self._nbrs(pos):
            c = self._cost(pos, v) + self.g[v]
            if c < best:
                best, nxt = c, v
        if nxt is None or best == INF:
            return 0
        return move_index(pos, nxt, self.W)


PLANNERS = {"astar": AStarFollower, "global-replan": GlobalReplanner, "local-replan": LocalReplanner,
            "dstar-lite": DStarLite}
