"""The dynamic grid: static map, moving obstacles, robots, global guidance and the local view.

One step (`GridWorld.step`, a single numba kernel):

1. **Moving obstacles**, in index order, one cell along their A* path (planned at
   reset between two random cells of the map's largest free region). An obstacle
   whose next cell holds another obstacle or a robot (a *conflict*) waits with
   probability ``p_wait`` (0.9), else steps back one cell along its path and
   reverses (if that cell is free too; otherwise it waits). At either end of its
   path it turns back, so stepping needs no search.
2. **Robots** move at once. A move off the map or into a static obstacle, into a
   cell an obstacle holds after phase 1, into a cell another robot also enters or
   stays in, or a swap with another robot is a *conflict*: the robot stays where
   it was (and so may block robots behind it; resolved to a fixed point). A robot
   may follow another one into the cell it leaves. Obstacles never enter a
   robot's cell, so a robot that stays is never hit.
3. **Guidance**: each robot has its A* path on the static map (start first). When a
   robot stands on path cell j at or after the first unreached one ``ptr``, it has
   reached N = j - ptr + 1 guidance cells (those skipped count) and ``ptr`` moves
   to j + 1 (the list is cut there).
4. **View**: a ``fov`` x ``fov`` window centred on each robot, four channels:
   static obstacles (cells off the map count as static), moving obstacles, other
   robots, the robot's remaining guidance cells; the last ``frames`` views stacked
   (oldest first; at reset the first view fills the stack).

With ``leave_at_goal`` a robot that reaches its goal leaves the grid.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from robomaze.gridnav.maps import largest_component
from robomaze.gridnav.search import MOVES, astar_flat, astar_many, bfs_flat

CONFLICT_NONE, CONFLICT_STATIC, CONFLICT_OBSTACLE, CONFLICT_ROBOT = 0, 1, 2, 3


@njit(cache=True)
def _render(static, H, W, occ_o, occ_r, rpos, active, path_idx, ptr, F, ring, slot):
    """Write each active robot's view into ``ring[i, slot]`` (4, F, F). Views wholly inside the
    map take a branch-free path, one channel at a time along contiguous rows (vectorised)."""
    half = F // 2
    for i in range(rpos.shape[0]):
        if not active[i]:
            continue
        pr = rpos[i] // W
        pc = rpos[i] % W
        out = ring[i, slot]
        me = i + 1
        pi = path_idx[i]
        pt = ptr[i]
        if pr - half >= 0 and pr + half < H and pc - half >= 0 and pc + half < W:
            for a in range(F):
                base = (pr - half + a) * W + pc - half
                for b in range(F):
                    out[0, a, b] = static[base + b]
                for b in range(F):
                    out[1, a, b] = occ_o[base + b] > 0
                for b in range(F):
                    v = occ_r[base + b]
                    out[2, a, b] = (v != 0) & (v != me)
                for b in range(F):
                    out[3, a, b] = pi[base + b] >= pt
            continue
        for a in range(F):
            r = pr - half + a
            for b in range(F):
                c = pc - half + b
                if r < 0 or r >= H or c < 0 or c >= W:
                    out[0, a, b] = 1
                    out[1, a, b] = 0
                    out[2, a, b] = 0
                    out[3, a, b] = 0
                    continue
                cell = r * W + c
                out[0, a, b] = static[cell]
                out[1, a, b] = 1 if occ_o[cell] else 0
                out[2, a, b] = 1 if (occ_r[cell] and occ_r[cell] != me) else 0
                out[3, a, b] = 1 if pi[cell] >= pt else 0


@njit(cache=True)
def _world_step(static, H, W, opath, olen, ok, odir, opos, occ_o, u, p_wait,
                rpos, rgoal, active, actions, occ_r, tgt, code, cnt, path_idx, ptr, gain, reached, leave,
                F, ring, slot):
    # 1. obstacles
    for i in range(opos.shape[0]):
        L = olen[i]
        if L < 2:
            continue
        k = ok[i]
        d = odir[i]
        if k + d < 0 or k + d >= L:
            d = -d
            odir[i] = d
        nxt = opath[i, k + d]
        if occ_o[nxt] == 0 and occ_r[nxt] == 0:
            occ_o[opos[i]] = 0
            occ_o[nxt] = 1
            opos[i] = nxt
            ok[i] = k + d
        elif u[i] >= p_wait:
            kb = k - d
            if 0 <= kb < L:
                back = opath[i, kb]
                if occ_o[back] == 0 and occ_r[back] == 0:
                    occ_o[opos[i]] = 0
                    occ_o[back] = 1
                    opos[i] = back
                    ok[i] = kb
                    odir[i] = -d
    # 2. robots: intended cells
    R = rpos.shape[0]
    for i in range(R):
        code[i] = 0
        gain[i] = 0
        reached[i] = 0
        if not active[i]:
            tgt[i] = -1
            continue
        p = rpos[i]
        a = actions[i]
        r = p // W + MOVES[a, 0]
        c = p % W + MOVES[a, 1]
        if a == 0:
            tgt[i] = p
        elif r < 0 or r >= H or c < 0 or c >= W or static[r * W + c]:
            tgt[i] = p
            code[i] = 1
        elif occ_o[r * W + c]:
            tgt[i] = p
            code[i] = 2
        else:
            tgt[i] = r * W + c
    changed = True
    while changed:
        changed = False
        for i in range(R):
            if active[i]:
                cnt[tgt[i]] = 0
        for i in range(R):
            if active[i]:
                cnt[tgt[i]] += 1
        for i in range(R):
            if active[i] and tgt[i] != rpos[i]:
                t = tgt[i]
                blocked = cnt[t] > 1
                if not blocked:
                    j = occ_r[t] - 1
                    if j >= 0 and j != i and tgt[j] == rpos[i]:
                        blocked = True
                if blocked:
                    tgt[i] = rpos[i]
                    code[i] = 3
                    changed = True
    # 3. apply moves, guidance, arrival
    for i in range(R):
        if active[i]:
            occ_r[rpos[i]] = 0
    for i in range(R):
        if not active[i]:
            continue
        p = tgt[i]
        rpos[i] = p
        occ_r[p] = i + 1
        j = path_idx[i, p]
        if j >= ptr[i]:
            gain[i] = j - ptr[i] + 1
            ptr[i] = j + 1
        if p == rgoal[i]:
            reached[i] = 1
    if leave:
        for i in range(R):
            if active[i] and reached[i]:
                active[i] = False
                occ_r[rpos[i]] = 0
    # 4. views: the newest frame overwrites the oldest slot of each robot's ring
    _render(static, H, W, occ_o, occ_r, rpos, active, path_idx, ptr, F, ring, slot)


class GridWorld:
    """Static map + moving obstacles + ``R`` robots (see the module docstring).

    Cells are ``(row, col)`` outside, flat ``r * W + c`` inside. ``reset`` takes the
    robots' starts and goals (checked) and draws the obstacles from ``rng``.
    """

    def __init__(self, static: np.ndarray, *, fov: int = 15, frames: int = 4, p_wait: float = 0.9,
                 leave_at_goal: bool = False):
        static = np.asarray(static, bool)
        if static.ndim != 2:
            raise ValueError(f"the static map must be 2-D, got shape {static.shape}")
        H, W = static.shape
        check_fov(fov, H, W)
        if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 1:
            raise ValueError(f"frames must be a positive integer, got {frames!r}")
        if not 0.0 <= float(p_wait) <= 1.0:
            raise ValueError(f"p_wait must lie in [0, 1], got {p_wait!r}")
        self.H, self.W, self.N = H, W, H * W
        self.static = static
        self.static_flat = np.ascontiguousarray(static.ravel().astype(np.uint8))
        self.fov, self.frames, self.p_wait = int(fov), int(frames), float(p_wait)
        self.leave_at_goal = bool(leave_at_goal)
        self.component = largest_component(static)
        self.free_cells = np.flatnonzero(self.component.ravel())

    # -- setup ------------------------------------------------------------------------------
    def astar(self, s: int, g: int) -> np.ndarray | None:
        out = np.empty(self.N, np.int64)
        n = astar_flat(self.static_flat, self.H, self.W, int(s), int(g), out)
        return None if n < 0 else out[:n].copy()

    def reset(self, starts, goals, n_obstacles: int, rng: np.random.Generator) -> None:
        starts = np.asarray(starts, np.int64).ravel()
        goals = np.asarray(goals, np.int64).ravel()
        R = starts.size
        self.R = R
        self.start, self.goal = starts.copy(), goals.copy()
        self.rpos = starts.copy()
        self.active = np.ones(R, np.bool_)
        self.paths: list[np.ndarray] = []
        self.path_idx = np.full((R, self.N), -1, np.int32)
        for i in range(R):
            p = self.astar(starts[i], goals[i])
            if p is None:
                raise ValueError(f"no free path between start {self.cell(starts[i])} and goal "
                                 f"{self.cell(goals[i])} on the static map")
            self.paths.append(p)
            self.path_idx[i, p] = np.arange(p.size, dtype=np.int32)
        self.ptr = np.ones(R, np.int64)
        self.occ_r = np.zeros(self.N, np.int64)
        self.occ_r[starts] = np.arange(1, R + 1)
        self._place_obstacles(int(n_obstacles), rng)
        self.t = 0
        self._ubuf, self._uk = None, 0
        self._tgt = np.empty(R, np.int64)
        self.code = np.zeros(R, np.int64)
        self.gain = np.zeros(R, np.int64)
        self.reached = np.zeros(R, np.int64)
        self._cnt = np.zeros(self.N, np.int64)
        # frames in a ring: slot ``head`` holds the newest; `stack` / `views` read them oldest first
        self.ring = np.zeros((R, self.frames, 4, self.fov, self.fov), np.uint8)
        self.head = 0
        # ring slots oldest first, per head position (a table: rebuilding it each step cost ~15 %
        # of a single-robot step)
        self._orders = (np.arange(1, self.frames + 1)[None, :] + np.arange(self.frames)[:, None]) % self.frames
        self._order = self._orders[0]
        _render(self.static_flat, self.H, self.W, self.occ_o, self.occ_r, self.rpos, self.active,
                self.path_idx, self.ptr, self.fov, self.ring, 0)
        self.ring[:] = self.ring[:, :1]
        if self.leave_at_goal:  # a robot that starts on its goal has arrived
            at = self.rpos == self.goal
            self.active[at] = False
            self.occ_r[self.rpos[at]] = 0

    def _place_obstacles(self, M: int, rng: np.random.Generator) -> None:
        taken = np.zeros(self.N, bool)
        taken[self.start] = True
        taken[self.goal] = True
        cand = self.free_cells[~taken[self.free_cells]]
        if M > cand.size:
            raise ValueError(f"{M} moving obstacles do not fit in the {cand.size} free cells left by the robots")
        cells = rng.choice(cand, size=M, replace=False) if M else np.empty(0, np.int64)
        ends = rng.choice(self.free_cells, size=M) if M else np.empty(0, np.int64)
        flat, off = astar_many(self.static_flat, self.H, self.W, cells.astype(np.int64), ends.astype(np.int64))
        self.olen = np.diff(off)
        L = int(self.olen.max()) if M else 1
        # padded rows: path k in opath[k, :olen[k]]
        self.opath = np.zeros((M, L), np.int64)
        if M:
            col = np.arange(flat.size) - np.repeat(off[:-1], self.olen)
            self.opath[np.repeat(np.arange(M), self.olen), col] = flat
        self.ok = np.zeros(M, np.int64)
        self.odir = np.ones(M, np.int64)
        self.opos = cells.astype(np.int64)
        self.occ_o = np.zeros(self.N, np.int64)
        self.occ_o[self.opos] = 1

    # -- stepping -----------------------------------------------------------------------------
    def step(self, actions, rng: np.random.Generator) -> None:
        """Advance one step. Afterwards ``code`` (conflict per robot), ``gain`` (guidance cells
        reached) and ``reached`` (at the goal this step) describe it."""
        acts = np.asarray(actions, np.int64)
        # uniforms for the obstacles' wait-or-back draws, drawn 64 steps at a time (a draw per
        # step costs as much as the step itself); the stream depends on the rng alone
        if self._ubuf is None or self._uk >= self._ubuf.shape[0]:
            self._ubuf = rng.random((64, self.opos.size))
            self._uk = 0
        u = self._ubuf[self._uk]
        self._uk += 1
        _world_step(self.static_flat, self.H, self.W, self.opath, self.olen, self.ok, self.odir, self.opos,
                    self.occ_o, u, self.p_wait, self.rpos, self.goal, self.active, acts, self.occ_r, self._tgt,
                    self.code, self._cnt, self.path_idx, self.ptr, self.gain, self.reached, self.leave_at_goal,
                    self.fov, self.ring, (self.head + 1) % self.frames)
        self.head = (self.head + 1) % self.frames
        self._order = self._orders[self.head]
        self.t += 1

    @property
    def stack(self) -> np.ndarray:
        """Every robot's frames, oldest first: a fresh (R, frames, 4, fov, fov) array."""
        return self.ring[:, self._order]

    def views(self, robots) -> np.ndarray:
        """The frames of ``robots`` (index list), oldest first, as one fresh array."""
        return self.ring[np.asarray(robots)[:, None], self._order[None, :]]

    def view(self, i: int) -> np.ndarray:
        return self.ring[i, self._order]

    # -- helpers -------------------------------------------------------------------------------
    def cell(self, flat) -> tuple[int, int]:
        return int(flat) // self.W, int(flat) % self.W

    def flat(self, cell) -> int:
        return int(cell[0]) * self.W + int(cell[1])

    def obstacle_grid(self) -> np.ndarray:
        return self.occ_o.reshape(self.H, self.W) > 0

    def guidance_left(self, i: int = 0) -> np.ndarray:
        """Flat cells of robot ``i``'s global path not yet reached."""
        return self.paths[i][self.ptr[i]:]


def check_fov(fov, H: int, W: int) -> None:
    if isinstance(fov, bool) or not isinstance(fov, (int, np.integer)) or fov < 1 or fov % 2 == 0:
        raise ValueError(f"fov must be an odd positive integer (the robot sits at its centre), got {fov!r}")
    if fov > min(H, W):
        raise ValueError(f"fov {fov} is larger than the {H}x{W} map")


def manhattan(a: int, b: int, W: int) -> int:
    return abs(a // W - b // W) + abs(a % W - b % W)


def sample_pair(world: GridWorld, rng: np.random.Generator, distance: int | None, taken=None,
                tries: int = 200) -> tuple[int, int]:
    """A start and a goal in the map's largest free region, ``distance`` apart in Manhattan
    distance (any when None), joined by a static path; neither in ``taken`` (bool over cells)."""
    cells = world.free_cells
    if taken is not None:
        cells = cells[~taken[cells]]
    if cells.size < 2:
        raise ValueError("fewer than two free cells to place a start and a goal")
    rows, cols = cells // world.W, cells % world.W
    for _ in range(tries):
        s = int(cells[rng.integers(cells.size)])
        if distance is None:
            g = int(cells[rng.integers(cells.size)])
            if g == s:
                continue
            return s, g
        md = np.abs(rows - s // world.W) + np.abs(cols - s % world.W)
        cand = cells[md == distance]
        if cand.size:
            return s, int(cand[rng.integers(cand.size)])
    raise ValueError(f"no start-goal pair at Manhattan distance {distance} found in {tries} tries on this "
                     f"{world.H}x{world.W} map")


def check_pair(world: GridWorld, start, goal) -> tuple[int, int]:
    """Flat (start, goal) from ``(row, col)`` cells; ValueError unless both are free and joined."""
    for label, cell in (("start", start), ("goal", goal)):
        r, c = int(cell[0]), int(cell[1])
        if not (0 <= r < world.H and 0 <= c < world.W):
            raise ValueError(f"{label} {tuple(cell)} lies outside the {world.H}x{world.W} map")
        if world.static[r, c]:
            raise ValueError(f"{label} {tuple(cell)} lies on a static obstacle")
    s, g = world.flat(start), world.flat(goal)
    d = np.empty(world.N, np.int64)
    bfs_flat(world.static_flat, world.H, world.W, s, d)
    if d[g] < 0:
        raise ValueError(f"no free path between start {tuple(start)} and goal {tuple(goal)}")
    return s, g
