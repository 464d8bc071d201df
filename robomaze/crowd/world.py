"""The kinematic crowd of seeds/000: discrete decisions, constant velocity, crashes.

Every decision step each active agent picks one of five actions that change its
velocity vector; then all agents move at constant velocity for ``dt`` seconds
unless the move would touch a wall or another agent. Collisions are checked on
the whole swept path (continuous collision detection, so nobody tunnels through
a wall or a neighbour): an agent whose path would touch a wall, or touch another
agent's path, does not move this step, its speed drops to zero and the event is
counted as a crash. Stopping agents can block agents behind them, so the check
repeats until no moving agent conflicts; the set of agents that stay still only
grows, so it ends, and since a still agent keeps a valid position no two discs
ever overlap and no disc ever enters a wall.

Numbers the source does not publish are robomaze's choices (documented in
`robomaze.envs.pedestrians_v0`): ``dt`` = 0.2 s, speed increment 0.3 m/s,
turn increment pi/8, sensing range 3 m.

Neighbour queries use a SciPy KD-tree (candidate colliding pairs and k nearest
neighbours); wall queries broadcast point-to-segment distances over all walls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from robomaze.crowd.geometry import V_MAX, Scenario, point_segment, sample_positions, swept_segment_distance

ACTIONS = ("speed_up", "slow_down", "turn_cw", "turn_ccw", "keep")
SPEED_UP, SLOW_DOWN, TURN_CW, TURN_CCW, KEEP = range(5)
_EPS = 1e-7  # clearance kept on top of the contact distance (float safety)
# Positions at every decision are overlap-free (strict). Within a step a straight
# path may clip a wall corner or a neighbour by the chord's sagitta; the largest
# possible at v_max and dt = 0.2 s is 0.3 - sqrt(0.3**2 - 0.18**2) = 0.06 m for
# walls and 0.12 m for two agents moving head-on. Allowing it lets agents slide
# round door jambs and round each other; crossing a wall is still caught (0 clearance).
_CLIP_WALL = 0.07
_CLIP_AGENT = 0.13
_PUSH_GAP = 1e-3
_TOUCH = 1e-5  # closer than contact + this counts as touching (> _EPS, < _PUSH_GAP)  # pushing separates discs a little beyond contact so validation passes


@dataclass(frozen=True)
class Rewards:
    """robomaze's reward choices (the source's values are not public)."""

    goal: float = 1.0  # on arrival
    crash_wall: float = -0.2  # per crash against a wall
    crash_agent: float = -0.2  # per crash against another agent
    step: float = -0.005  # every decision while not arrived
    progress: float = 0.1  # per metre of goal distance gained (potential-style shaping)


@dataclass
class StepResult:
    rewards: np.ndarray  # (N,) for the agents that were active before the step
    arrived: np.ndarray  # (N,) bool: arrived during this step
    crash_wall: np.ndarray  # (N,) bool
    crash_agent: np.ndarray  # (N,) bool
    terms: dict  # reward terms, each (N,)


def obs_dim(k_neighbours: int) -> int:
    return 6 + 4 + 4 * k_neighbours


def obs_names(k_neighbours: int) -> list[str]:
    names = ["speed", "heading_cos", "heading_sin", "goal_x", "goal_y", "goal_dist",
             "wall0_x", "wall0_y", "wall1_x", "wall1_y"]
    for j in range(k_neighbours):
        names += [f"nb{j}_x", f"nb{j}_y", f"nb{j}_vx", f"nb{j}_vy"]
    return names


class CrowdWorld:
    """``n_agents`` discs in ``scenario`` under the kinematic model above.

    State (arrays over all agents): ``pos`` (N, 2), ``heading`` (N,), ``speed``
    (N,), ``active`` (N,) bool, ``arrival_step`` (N,) (-1 until arrived),
    ``path_length`` (N,), ``crashes_wall`` / ``crashes_agent`` (N,) counts.
    """

    def __init__(self, scenario: Scenario, n_agents: int, *, dt: float = 0.2, dv: float = 0.3,
                 dtheta: float = np.pi / 8, sensing: float = 3.0, v_max: float = V_MAX,
                 rewards: Rewards | None = None, push_iters: int = 10,
                 push_still: bool = True):
        if n_agents < 1:
            raise ValueError(f"n_agents must be >= 1, got {n_agents}")
        for name, val in (("dt", dt), ("dv", dv), ("dtheta", dtheta), ("sensing", sensing), ("v_max", v_max)):
            if not val > 0:
                raise ValueError(f"{name} must be > 0, got {val}")
        self.scenario, self.n = scenario, int(n_agents)
        self.dt, self.dv, self.dtheta, self.sensing, self.v_max = float(dt), float(dv), float(dtheta), \
            float(sensing), float(v_max)
        self.r = scenario.radius
        self.k = scenario.k_neighbours
        self.rewards = rewards or Rewards()
        if push_iters < 0:
            raise ValueError(f"push_iters must be >= 0, got {push_iters}")
        self.push_iters, self.push_still = int(push_iters), bool(push_still)
        self.group = scenario.group_of(self.n)
        goals = [scenario.groups[g].goal for g in self.group]
        self._target = np.array([g.target for g in goals], dtype=np.float64)  # (N, 2, 2)
        self._axis = np.array([g.axis for g in goals])
        self._thr = np.array([g.threshold for g in goals])
        self._sign = np.array([g.sign for g in goals], dtype=np.float64)
        self._walls = np.asarray(scenario.walls, dtype=np.float64)
        self.dim = obs_dim(self.k)
        self.pos = np.zeros((self.n, 2))
        self.heading = np.zeros(self.n)
        self._clear(active=False)
        self._idx_cache = None

    # ------------------------------------------------------------------ set-up
    def reset(self, rng: np.random.Generator, *, positions: np.ndarray | None = None,
              headings: np.ndarray | None = None) -> None:
        rects = np.array([self.scenario.groups[g].spawn for g in self.group], dtype=np.float64)
        if positions is None:
            self.pos = sample_positions(rng, rects, self.r, self._walls)
        else:
            positions = np.asarray(positions, dtype=np.float64)
            if positions.shape != (self.n, 2):
                raise ValueError(f"positions must have shape {(self.n, 2)}, got {positions.shape}")
            self.pos = positions.copy()
            self._check_valid("given positions")
        if headings is None:
            centre = np.array([self.scenario.groups[g].heading if self.scenario.groups[g].heading is not None
                               else 0.0 for g in self.group])
            spread = np.array([self.scenario.groups[g].heading_spread for g in self.group])
            self.heading = _wrap(centre + rng.uniform(-1.0, 1.0, self.n) * spread)
        else:
            self.heading = _wrap(np.asarray(headings, dtype=np.float64).reshape(self.n))
        self._clear(active=True)
        self._goal_dist = self._goal_vectors(self.pos)[1]

    def _clear(self, *, active: bool) -> None:
        """Speeds, counters and caches of a fresh episode (positions and headings aside)."""
        self.speed = np.zeros(self.n)
        self.active = np.full(self.n, active, dtype=bool)
        self.arrival_step = np.full(self.n, -1)
        self.path_length = np.zeros(self.n)
        self.crashes_wall = np.zeros(self.n, dtype=np.int64)
        self.crashes_agent = np.zeros(self.n, dtype=np.int64)
        self.steps = 0
        self._tree = None
        self._wall_cache = None

    def _check_valid(self, what: str) -> None:
        idx = np.flatnonzero(self.active) if self.active.any() else np.arange(self.n)
        p = self.pos[idx]
        if len(p) > 1:
            d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            if d.min() < 2 * self.r:
                raise ValueError(f"{what}: two agents overlap (centre distance {d.min():.3f} m < {2 * self.r} m)")
        if point_segment(p, self._walls)[0].min() < self.r:
            raise ValueError(f"{what}: an agent overlaps a wall")

    # ---------------------------------------------------------------- dynamics
    def step(self, actions: np.ndarray) -> StepResult:
        """Apply one action per agent (entries of inactive agents are ignored)."""
        actions = np.asarray(actions)
        if actions.shape != (self.n,):
            raise ValueError(f"actions must have shape ({self.n},), got {actions.shape}")
        idx = np.flatnonzero(self.active)
        n = self.n
        rew = np.zeros(n)
        arrived = np.zeros(n, dtype=bool)
        cw = np.zeros(n, dtype=bool)
        ca = np.zeros(n, dtype=bool)
        terms = {k: np.zeros(n) for k in ("goal", "crash_wall", "crash_agent", "step", "progress")}
        if len(idx) == 0:
            return StepResult(rew, arrived, cw, ca, terms)
        a = actions[idx].astype(np.int64)
        if a.min() < 0 or a.max() > 4:
            raise ValueError(f"actions must lie in 0..4 ({ACTIONS}), got {sorted(set(a.tolist()))}")
        sp = np.clip(self.speed[idx] + self.dv * ((a == SPEED_UP).astype(float) - (a == SLOW_DOWN)), 0.0, self.v_max)
        hd = _wrap(self.heading[idx] + self.dtheta * ((a == TURN_CCW).astype(float) - (a == TURN_CW)))
        p = self.pos[idx]
        disp = (sp * self.dt)[:, None] * np.stack([np.cos(hd), np.sin(hd)], 1)
        moving = sp > 0
        self._idx_cache = idx
        new_p, crash_w, crash_a = self._resolve(p, disp, moving)
        moved = new_p - p
        achieved = np.hypot(moved[:, 0], moved[:, 1])
        # a crash costs speed: the agent keeps at most what it actually covered
        sp = np.where(crash_w | crash_a, np.minimum(sp, achieved / self.dt), sp)
        disp = moved
        moving = achieved > 0
        self.pos[idx] = new_p
        self.speed[idx] = sp
        self.heading[idx] = hd
        self.path_length[idx] += np.hypot(disp[:, 0], disp[:, 1]) * moving
        self.crashes_wall[idx] += crash_w
        self.crashes_agent[idx] += crash_a
        self.steps += 1
        gd_new = self._goal_vectors(new_p, idx)[1]
        progress = self._goal_dist[idx] - gd_new
        self._goal_dist[idx] = gd_new
        arr = self._sign[idx] * (new_p[np.arange(len(idx)), self._axis[idx]] - self._thr[idx]) >= 0.0
        R = self.rewards
        terms["goal"][idx] = R.goal * arr
        terms["crash_wall"][idx] = R.crash_wall * crash_w
        terms["crash_agent"][idx] = R.crash_agent * crash_a
        terms["step"][idx] = R.step * ~arr
        terms["progress"][idx] = R.progress * progress
        for v in terms.values():
            rew += v
        arrived[idx] = arr
        cw[idx], ca[idx] = crash_w, crash_a
        if arr.any():
            gone = idx[arr]
            self.active[gone] = False
            self.arrival_step[gone] = self.steps
            self.speed[gone] = 0.0
        self._tree = None
        self._wall_cache = None
        return StepResult(rew, arrived, cw, ca, terms)

    def _resolve(self, p: np.ndarray, disp: np.ndarray, moving: np.ndarray):
        """New positions of the active agents: propose ``p + disp``, push overlapping
        movers apart and out of walls for ``push_iters`` rounds (position-based,
        still agents never pushed), then validate every path with a continuous
        check and keep in place whoever still conflicts. Returns (new positions,
        wall-crash flags, agent-crash flags)."""
        m, r, walls = len(p), self.r, self._walls
        q = p + disp * moving[:, None]
        crash_w = np.zeros(m, dtype=bool)
        crash_a = np.zeros(m, dtype=bool)
        if not moving.any():
            return p.copy(), crash_w, crash_a
        wd0 = self._wall_cache if self._wall_cache is not None else point_segment(p, walls)[0]
        near_wall = np.flatnonzero(wd0.min(1) < r + self.v_max * self.dt + 0.1)
        pairs = np.empty((0, 2), dtype=np.int64)
        if m > 1:
            tree = self._tree if self._tree is not None else cKDTree(p)
            pairs = tree.query_pairs(2 * r + 2 * self.v_max * self.dt + 0.05, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        # who gives way: of two touching agents the one farther from its goal takes
        # the push (the one behind yields), which also breaks arches at a door
        gdist = self._goal_dist[self._idx_cache]
        if self.push_still:
            wi = (gdist[i] > gdist[j]).astype(float)
        else:
            # still agents are immovable; of two movers the one behind yields
            mi, mj = moving[i], moving[j]
            wi = np.where(mi & mj, gdist[i] > gdist[j], mi).astype(float)
        contact = 2 * r + _PUSH_GAP
        # only pairs / agents touched by the last round's changes can overlap anew
        dirty = moving.copy()
        near = np.zeros(m, dtype=bool)
        near[near_wall] = True
        for _ in range(self.push_iters):
            changed = np.zeros(m, dtype=bool)
            if len(i):
                sel = np.flatnonzero(dirty[i] | dirty[j])
                if len(sel):
                    si, sj = i[sel], j[sel]
                    diff = q[si] - q[sj]
                    d = np.hypot(diff[:, 0], diff[:, 1])
                    over = d < 2 * r + _TOUCH  # only real contacts push, resting neighbours stay put
                    if over.any():
                        oi, oj, ws = si[over], sj[over], wi[sel[over]]
                        n_ = diff[over] / np.maximum(d[over], 1e-12)[:, None]
                        depth = (contact - d[over])[:, None]
                        corr = np.zeros_like(q)
                        np.add.at(corr, oi, depth * ws[:, None] * n_)
                        np.add.at(corr, oj, -depth * (1.0 - ws)[:, None] * n_)
                        q += corr
                        crash_a[oi[ws > 0]] = True
                        crash_a[oj[ws < 1]] = True
                        changed[oi[ws > 0]] = True
                        changed[oj[ws < 1]] = True
            cand = np.flatnonzero(near & (dirty | changed))
            if len(cand):
                dq, cq = point_segment(q[cand], walls)
                pen = dq < r + _TOUCH
                if pen.any():
                    hit = pen.any(1)
                    ch, dq, cq, pen = cand[hit], dq[hit], cq[hit], pen[hit]
                    nrm = (q[ch, None, :] - cq) / np.maximum(dq, 1e-12)[..., None]
                    out = np.where(pen, r + _PUSH_GAP - dq, 0.0)[..., None] * nrm
                    q[ch] += out.sum(1)
                    crash_w[ch] = True
                    changed[ch] = True
            dirty = changed
            if not dirty.any():
                break
        # validation: a path that touches a wall keeps the agent where it was
        chk = near_wall[np.any(q[near_wall] != p[near_wall], axis=1)]
        if len(chk):
            bad = (swept_segment_distance(p[chk], q[chk], walls).min(1) < r - _CLIP_WALL) | \
                (point_segment(q[chk], walls)[0].min(1) < r + _EPS)
            q[chk[bad]] = p[chk[bad]]
            crash_w[chk[bad]] = True
        mv = np.any(q != p, axis=1)
        if len(i):
            d0 = p[i] - p[j]
            while True:
                live = mv[i] | mv[j]
                if not live.any():
                    break
                dv_ = (q[i] - p[i]) * mv[i, None] - (q[j] - p[j]) * mv[j, None]
                vv = (dv_ * dv_).sum(1)
                t = np.clip(-(d0 * dv_).sum(1) / np.maximum(vv, 1e-18), 0.0, 1.0)
                c = d0 + t[:, None] * dv_
                e = d0 + dv_
                conflict = live & (((c * c).sum(1) < (2 * r - _CLIP_AGENT) ** 2) |
                                   ((e * e).sum(1) < (2 * r + _EPS) ** 2))
                if not conflict.any():
                    break
                # of two movers in conflict the one farther from its goal stays
                # (the one behind waits); a mover meeting a still agent stays
                ci, cj = i[conflict], j[conflict]
                both = mv[ci] & mv[cj]
                j_yields = gdist[cj] > gdist[ci]
                stay = np.where(both, np.where(j_yields, cj, ci), np.where(mv[ci], ci, cj))
                q[stay] = p[stay]
                mv[stay] = False
                crash_a[stay] = True
        return q, crash_w, crash_a

    # ------------------------------------------------------------ observation
    def _goal_vectors(self, p: np.ndarray, idx: np.ndarray | None = None):
        tg = self._target if idx is None else self._target[idx]
        a, ab = tg[:, 0], tg[:, 1] - tg[:, 0]
        t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-18), 0.0, 1.0)
        g = a + t[:, None] * ab - p
        return g, np.hypot(g[:, 0], g[:, 1])

    def observe(self) -> np.ndarray:
        """Deictic observation of every agent, (N, dim) float32, in the agent's own
        frame (x ahead, y to the left). Rows of inactive agents are zeros.

        Layout (see `obs_names`): own speed / v_max; heading (cos, sin) in the
        world frame; unit goal direction (ego) and goal distance / scenario extent;
        the two nearest walls and the k nearest neighbours as *proximity vectors*:
        unit direction (ego) times ``max(0, 1 - gap / sensing)``, where gap is the
        free distance between surfaces, so absent or out-of-range ones read 0; each
        neighbour also gives its velocity relative to the agent (ego) / v_max,
        times the same proximity factor.
        """
        out = np.zeros((self.n, self.dim), dtype=np.float32)
        idx = np.flatnonzero(self.active)
        m = len(idx)
        if m == 0:
            return out
        p, hd, sp = self.pos[idx], self.heading[idx], self.speed[idx]
        c, s = np.cos(hd), np.sin(hd)
        feats = np.empty((m, self.dim))
        feats[:, 0] = sp / self.v_max
        feats[:, 1], feats[:, 2] = c, s
        g, gd = self._goal_vectors(p, idx)
        safe = np.where(gd > 1e-12, gd, 1.0)
        gx, gy = g[:, 0] / safe, g[:, 1] / safe
        gx = np.where(gd > 1e-12, gx, 1.0)
        feats[:, 3] = c * gx + s * gy
        feats[:, 4] = -s * gx + c * gy
        feats[:, 5] = gd / self.scenario.extent
        # two nearest walls
        wd, wc = point_segment(p, self._walls)
        self._wall_cache = wd
        order = np.argsort(wd, axis=1)[:, :2]
        rows = np.arange(m)[:, None]
        d2, c2 = wd[rows, order], wc[rows, order]  # (m, 2), (m, 2, 2)
        rel = c2 - p[:, None, :]
        prox = np.clip(1.0 - (d2 - self.r) / self.sensing, 0.0, 1.0) / np.maximum(d2, 1e-12)
        ex = (c[:, None] * rel[..., 0] + s[:, None] * rel[..., 1]) * prox
        ey = (-s[:, None] * rel[..., 0] + c[:, None] * rel[..., 1]) * prox
        feats[:, 6], feats[:, 7], feats[:, 8], feats[:, 9] = ex[:, 0], ey[:, 0], ex[:, 1], ey[:, 1]
        # k nearest neighbours
        k = self.k
        nb = np.zeros((m, k, 4))
        if m > 1:
            self._tree = tree = cKDTree(p)
            kk = min(k + 1, m)
            dist, nn = tree.query(p, k=kk, distance_upper_bound=self.sensing + 2 * self.r)
            dist, nn = dist.reshape(m, kk)[:, 1:], nn.reshape(m, kk)[:, 1:]
            ok = np.isfinite(dist)
            nn = np.where(ok, nn, 0)
            rel = p[nn] - p[:, None, :]
            v = sp[:, None] * np.stack([c, s], 1)
            rv = (v[nn] - v[:, None, :]) / self.v_max
            dd = np.where(ok, dist, 1.0)
            prox = np.where(ok, np.clip(1.0 - (dd - 2 * self.r) / self.sensing, 0.0, 1.0), 0.0)
            cc, ss = c[:, None], s[:, None]
            nb[:, :kk - 1, 0] = (cc * rel[..., 0] + ss * rel[..., 1]) * prox / dd
            nb[:, :kk - 1, 1] = (-ss * rel[..., 0] + cc * rel[..., 1]) * prox / dd
            nb[:, :kk - 1, 2] = (cc * rv[..., 0] + ss * rv[..., 1]) * prox
            nb[:, :kk - 1, 3] = (-ss * rv[..., 0] + cc * rv[..., 1]) * prox
        feats[:, 10:] = nb.reshape(m, 4 * k)
        out[idx] = feats
        return out

    # ---------------------------------------------------------------- helpers
    @property
    def time(self) -> float:
        return self.steps * self.dt

    def velocities(self) -> np.ndarray:
        return self.speed[:, None] * np.stack([np.cos(self.heading), np.sin(self.heading)], 1)

    def min_clearances(self) -> tuple[float, float]:
        """(least centre distance between active agents, least agent-wall distance)."""
        idx = np.flatnonzero(self.active)
        p = self.pos[idx]
        if len(p) == 0:
            return np.inf, np.inf
        wall = float(point_segment(p, self._walls)[0].min())
        if len(p) < 2:
            return np.inf, wall
        d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        return float(d.min()), wall

    def greedy_actions(self, obs: np.ndarray | None = None, *, cruise: float = 1.34,
                       tol: float = np.pi / 16) -> np.ndarray:
        """Walk-to-goal baseline: turn towards the goal, then hold ``cruise`` m/s."""
        obs = self.observe() if obs is None else obs
        return greedy_from_obs(obs, self.v_max, cruise=cruise, tol=tol)


def greedy_from_obs(obs: np.ndarray, v_max: float = V_MAX, *, cruise: float = 1.34,
                    tol: float = np.pi / 16) -> np.ndarray:
    """The greedy walk-to-goal rule on observation rows (only goal and own speed used)."""
    obs = np.atleast_2d(obs)
    ang = np.arctan2(obs[:, 4], obs[:, 3])
    speed = obs[:, 0] * v_max
    act = np.full(len(obs), KEEP)
    act[speed < cruise - 0.15] = SPEED_UP
    act[speed > cruise + 0.15] = SLOW_DOWN
    act[ang > tol] = TURN_CCW
    act[ang < -tol] = TURN_CW
    return act


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
