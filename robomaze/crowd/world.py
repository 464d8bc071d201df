"""The kinematic crowd of seeds/000: discrete decisions, constant velocity, crashes.

Every decision step each active agent picks one of five actions that change its
velocity vector; then all agents move at constant velocity for ``dt`` seconds
("constant velocity unless there is a crash", seeds/000 slide 22).

Physics (agent-neutral by default): the world only keeps discs from
overlapping, and contact is mutual (``contact="mutual"``, the default since
issue 15's third pass): all moves of a decision are resolved together as the
rigid limit of Helbing, Farkas and Vicsek's body force, each contact pushing
both discs with equal and opposite impulses (`robomaze.crowd.kernels.mutual_moves`).
A walker pressing a standing disc moves it; two pressing into each other
stop; a move into a wall slides along it (frictionless). No disc ever overlaps
another or enters a wall. Nothing else: nobody is steered round anybody, no
one is given way to. Avoiding, queueing and lane forming are the agents' job.

``contact="sequential"`` is the model of the earlier passes: agents move one
after another, nearest to their goal first, each against the others as fixed
obstacles where they stand now, stopping at contact and sliding along it (a
standing disc is then an anchor nobody can move). Two helpers that make the
world do some of the agents' job are named options of that model, off by
default (``physics={...}``, `PHYSICS_DEFAULTS`):

* ``push_depth`` (0): a mover may push discs behind it (farther from their
  goal, not yet moved) out of its way, in chains up to this deep; breaks the
  two-disc arches rigid discs form at a 0.8 m door.
* ``keep_right`` (False): a walker meeting an oncoming disc goes round it on
  its right with the whole rest of its move.
* ``max_contacts`` (4): contacts one move may slide past before it stops.

With both helpers on (the world of issue 7) a greedy walk-to-goal rule that
ignores everyone evacuates the room; with them off it gets 1-7 % of 90 out
(issue 15), and 3-4 % with the mutual contact (scripts/crowd_door_probe.py). A crash costs reward, not speed: ``speed`` and ``heading`` stay what
the actions made them, ``vel`` is the velocity actually achieved. Details in
`robomaze.crowd.kernels` (compiled with numba).

Numbers the source does not publish are robomaze's choices (documented in
`robomaze.envs.pedestrians_v0`): ``dt`` = 0.2 s, speed increment 0.3 m/s,
turn increment pi/8, sensing range 3 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robomaze.crowd import kernels as _kernels
from robomaze.crowd.geometry import V_MAX, Scenario, point_segment, sample_positions, start_capacity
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


PHYSICS_DEFAULTS = {"contact": "mutual", "push_depth": 0, "keep_right": False, "max_contacts": 4}
CONTACTS = ("mutual", "sequential")


def physics_options(physics: dict | None) -> dict:
    """The full physics options: ``PHYSICS_DEFAULTS`` updated by ``physics``;
    an unknown key or a bad value is a ValueError."""
    out = dict(PHYSICS_DEFAULTS)
    physics = dict(physics or {})
    unknown = sorted(set(physics) - set(out))
    if unknown:
        raise ValueError(f"unknown physics option(s) {unknown}: expected some of {sorted(out)}")
    out.update(physics)
    if isinstance(out["push_depth"], bool) or int(out["push_depth"]) != out["push_depth"] or out["push_depth"] < 0:
        raise ValueError(f"physics push_depth must be an int >= 0, got {out['push_depth']!r}")
    if isinstance(out["max_contacts"], bool) or int(out["max_contacts"]) != out["max_contacts"] \
            or out["max_contacts"] < 1:
        raise ValueError(f"physics max_contacts must be an int >= 1, got {out['max_contacts']!r}")
    if not isinstance(out["keep_right"], (bool, np.bool_)):
        raise ValueError(f"physics keep_right must be True or False, got {out['keep_right']!r}")
    if out["contact"] not in CONTACTS:
        raise ValueError(f"physics contact must be one of {CONTACTS}, got {out['contact']!r}")
    if out["contact"] == "mutual" and (out["push_depth"] or out["keep_right"]):
        raise ValueError("physics push_depth and keep_right are options of contact='sequential' "
                         "(the mutual contact resolves every push itself)")
    return {"contact": out["contact"], "push_depth": int(out["push_depth"]), "keep_right": bool(out["keep_right"]),
            "max_contacts": int(out["max_contacts"])}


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
                 rewards: Rewards | None = None, physics: dict | None = None):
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
        # contacts a move may slide past; how deep a chain of pushes may go
        # (0: nobody is pushed, movers only slide); whether an oncoming disc is
        # passed on the right (see robomaze.crowd.kernels)
        self.physics = physics_options(physics)
        self.max_contacts = self.physics["max_contacts"]
        self.push_depth = self.physics["push_depth"]
        self.keep_right = self.physics["keep_right"]
        self.group = scenario.group_of(self.n)
        for g, grp in enumerate(scenario.groups):
            cap = start_capacity(grp.spawn, self.r)
            want = int((self.group == g).sum())
            if want > cap:
                raise ValueError(f"{want} agents do not fit the start area of group {grp.name!r} "
                                 f"({scenario.name}): it holds at most {cap} discs of radius {self.r} m")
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
        # the mutual contact's impulses of the last step (the solver's start)
        self._warm = np.zeros((self.n, self.n))
        self._warm_w = np.zeros((self.n, len(self._walls)))

    def _check_valid(self, what: str) -> None:
        p = self.pos
        if len(p) > 1:
            d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            if d.min() < 2 * self.r:
                i, j = np.unravel_index(np.argmin(d), d.shape)
                raise ValueError(f"{what}: agents {i} and {j} overlap (centre distance {d.min():.3f} m < "
                                 f"{2 * self.r} m)")
        wd = point_segment(p, self._walls)[0].min(1)
        if wd.min() < self.r:
            raise ValueError(f"{what}: agent {int(np.argmin(wd))} lies in a wall (centre {wd.min():.3f} m from it, "
                             f"radius {self.r} m)")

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
                        self.push_depth, self.keep_right, tv, flags, self.physics["contact"] == "mutual",
                        _kernels.SWEEPS, self._warm, self._warm_w, _kernels.KKT_TOL)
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

    def wanted_moves(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the next step's actions ask for before any contact: (active indices, ux, uy)
        in metres, by the step's own rule (`kernels.wanted_moves`); the world is not changed."""
        idx = np.flatnonzero(self.active).astype(np.int64)
        ux, uy = np.zeros(self.n), np.zeros(self.n)
        _kernels.wanted_moves(idx, np.asarray(actions, dtype=np.int64), self.speed.copy(), self.heading.copy(),
                              self.dt, self.dv, self.dtheta, self.v_max, ux, uy)
        return idx, ux, uy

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
