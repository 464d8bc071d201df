"""The kinematic crowd of seeds/000: discrete decisions, constant velocity, crashes.

Every decision step each active agent picks one of five actions that change its
velocity vector; then all agents move at constant velocity for ``dt`` seconds
unless the move would touch a wall or another agent. A move that would touch is
resolved without overlap and counted as a crash: the agent stops at the moment
of contact and slides on with the tangential part of the rest of its move, so
crowds flow along walls and round each other instead of freezing at the first
touch. Agents move one after another, nearest to their goal first, each against
everyone where they stand now, so no two discs ever overlap and no disc ever
enters a wall. A mover may push discs behind it (farther from their goal, not
yet moved) out of its way, which breaks the arches rigid discs would otherwise
form at a narrow door, and passes an oncoming disc on its right. A crash costs
reward, not speed: ``speed`` and ``heading`` stay what the actions made them,
``vel`` is the velocity actually achieved. Details in `robomaze.crowd.kernels`
(compiled with numba).

Numbers the source does not publish are robomaze's choices (documented in
`robomaze.envs.pedestrians_v0`): ``dt`` = 0.2 s, speed increment 0.3 m/s,
turn increment pi/8, sensing range 3 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robomaze.crowd.geometry import V_MAX, Scenario, point_segment, sample_positions
from robomaze.crowd.kernels import goal_distances, greedy_kernel, observe_kernel, step_kernel

ACTIONS = ("speed_up", "slow_down", "turn_cw", "turn_ccw", "keep")
SPEED_UP, SLOW_DOWN, TURN_CW, TURN_CCW, KEEP = range(5)
_TERMS = ("goal", "crash_wall", "crash_agent", "step", "progress")


@dataclass(frozen=True)
class Rewards:
    """robomaze's reward choices (the source's values are not public)."""

    goal: float = 1.0  # on arrival
    # Every contact is a crash (sliding along a wall, queueing at the door), so a
    # contact costs a fraction of a decision's progress: at -0.2 standing still
    # paid better than queueing and VQQL learned to stand (issue 7, part B).
    crash_wall: float = -0.01  # per crash against a wall
    crash_agent: float = -0.01  # per crash against another agent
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
                 rewards: Rewards | None = None, max_contacts: int = 4, push_depth: int = 8,
                 keep_right: bool = True):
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
        if max_contacts < 1 or push_depth < 0:
            raise ValueError(f"max_contacts must be >= 1 and push_depth >= 0, got {max_contacts}, {push_depth}")
        # contacts a move may slide past; how deep a chain of pushes may go
        # (0: nobody is pushed, movers only slide)
        self.max_contacts, self.push_depth = int(max_contacts), int(push_depth)
        # an oncoming disc is passed on the right (see robomaze.crowd.kernels)
        self.keep_right = bool(keep_right)
        self.group = scenario.group_of(self.n)
        goals = [scenario.groups[g].goal for g in self.group]
        self._target = np.array([g.target for g in goals], dtype=np.float64)  # (N, 2, 2)
        self._axis = np.array([g.axis for g in goals], dtype=np.int64)
        self._thr = np.array([g.threshold for g in goals], dtype=np.float64)
        self._sign = np.array([g.sign for g in goals], dtype=np.float64)
        self._walls = np.asarray(scenario.walls, dtype=np.float64)
        self.dim = obs_dim(self.k)
        self._par_of = None  # the (parameters, rewards) self._par was built from
        self._no_bounds = (np.full(self.dim, -np.inf, np.float32), np.full(self.dim, np.inf, np.float32))
        self.pos = np.zeros((self.n, 2))
        self.heading = np.zeros(self.n)
        self._goal_dist = np.zeros(self.n)
        self._clear(active=False)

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
        goal_distances(self.pos, self._target, self._goal_dist)

    def _clear(self, *, active: bool) -> None:
        """Speeds, counters and caches of a fresh episode (positions and headings aside)."""
        self.speed = np.zeros(self.n)
        self.vel = np.zeros((self.n, 2))
        self.active = np.full(self.n, active, dtype=bool)
        self.arrival_step = np.full(self.n, -1, dtype=np.int64)
        self.path_length = np.zeros(self.n)
        self.crashes_wall = np.zeros(self.n, dtype=np.int64)
        self.crashes_agent = np.zeros(self.n, dtype=np.int64)
        self.steps = 0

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
        act = actions.astype(np.int64, copy=False)
        R = self.rewards
        key = (self.dt, self.dv, self.dtheta, self.v_max, self.r, R)
        if key != self._par_of:  # parameters or rewards may be changed between steps
            self._par = np.array([self.dt, self.dv, self.dtheta, self.v_max, self.r, R.goal, R.crash_wall,
                                  R.crash_agent, R.step, R.progress])
            self._par_of = key
        tv = np.zeros((6, self.n))
        flags = np.zeros((3, self.n), dtype=bool)
        m = step_kernel(self.pos, self.heading, self.speed, self.vel, self.active, act, self._walls, self._target,
                        self._axis, self._thr, self._sign, self._goal_dist, self.path_length, self.crashes_wall,
                        self.crashes_agent, self.arrival_step, self.steps, self._par, self.max_contacts,
                        self.push_depth, self.keep_right, tv, flags)
        if m < 0:
            bad = sorted(set(act[self.active].tolist()) - set(range(len(ACTIONS))))
            raise ValueError(f"actions must lie in 0..4 ({ACTIONS}), got {bad}")
        if m:
            self.steps += 1
        terms = dict(zip(_TERMS, tv))
        return StepResult(tv[5], flags[2], flags[0], flags[1], terms)

    # ------------------------------------------------------------ observation
    def observe(self, out: np.ndarray | None = None, *, bounds: tuple | None = None) -> np.ndarray:
        """Deictic observation of every agent, (N, dim) float32, in the agent's own
        frame (x ahead, y to the left). Rows of inactive agents are zeros.

        Layout (see `obs_names`): own speed / v_max; heading (cos, sin) in the
        world frame; unit goal direction (ego) and goal distance / scenario extent;
        the two nearest walls and the k nearest neighbours as *proximity vectors*:
        unit direction (ego) times ``max(0, 1 - gap / sensing)``, where gap is the
        free distance between surfaces, so absent or out-of-range ones read 0; each
        neighbour also gives its velocity relative to the agent (ego) / v_max,
        times the same proximity factor. ``out``: an (N, dim) float32 array to
        fill instead of a new one; ``bounds``: (low, high) arrays of length dim
        every feature is clipped to (an observation space's bounds).
        """
        lo, hi = self._no_bounds if bounds is None else bounds
        if out is None:
            out = np.empty((self.n, self.dim), dtype=np.float32)
        elif out.shape != (self.n, self.dim) or out.dtype != np.float32:
            raise ValueError(f"out must be float32 of shape {(self.n, self.dim)}, got {out.dtype} {out.shape}")
        observe_kernel(self.pos, self.heading, self.speed, self.vel, self.active, self._walls, self._target, self.r,
                       self.v_max, self.sensing, self.scenario.extent, self.k, lo, hi, out)
        return out

    # ---------------------------------------------------------------- helpers
    @property
    def time(self) -> float:
        return self.steps * self.dt

    def velocities(self) -> np.ndarray:
        """Velocity each agent actually achieved over the last decision (N, 2);
        ``speed`` / ``heading`` are what its actions asked for."""
        return self.vel.copy()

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
    if obs.dtype not in (np.float32, np.float64):
        obs = obs.astype(np.float64)
    act = np.empty(len(obs), dtype=np.int64)
    greedy_kernel(np.ascontiguousarray(obs), float(v_max), float(cruise), float(tol), act)
    return act


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
