"""Planning models for the iCub's board: what the robot plans on, for a maze it knows.

The robot knows the maze its eye read (`robomaze.vision`), never the true one,
and it knows its own board only nominally: a simulated twin built from the
nominal parameters (`IcubBoardWorld` with the env's arguments), never the
episode's drawn servo errors, latency, rolling resistance, restitution or
camera pose (`robomaze.robot.variation`). Each model here is built on such a
twin of the given maze.

The env's five actions: 1..4 the diagonals NE, NW, SW, SE; 0 the random tilt,
the uniform mixture of the four axis tilts N, E, S, W.

* ``"mdp"``: the tilt MDP (`robomaze.maze.tilt_model`), no physics.
* ``"reachable"``: the thesis's sample-based model where it matters. On the twin,
  macro tilts are run from the start and, breadth first, from the state each new
  rest cell was first reached in (the simulation continues from there: arm,
  ball and time as they were); one sample per cell and tilt, about 0.1 s each.
  If no sampled diagonal route reaches the goal, the random tilt is sampled too:
  its four outcomes from every state explored so far, and all eight tilts from
  the cells that reveals. Where the random tilt was not sampled from a sampled
  cell the model keeps the ball where it is (the planner does not count on an
  untried move). Cells never reached keep the MDP's transitions. Where the
  MDP splits a sampled tilt at a corner tie, the twin's one look is a look, not
  the truth: the tie's fitted distribution stays in with weight ``TIE_PRIOR``
  (0.2 looks). Without it a twin whose every tie fell the likely way calls a
  hard maze unreachable, and the plan degenerates into random tilts.
* ``"sampled"``: `robomaze.maze.sampled.sample_model` on the twin, ``samples``
  runs of all eight tilts from every free cell (slow: ~1000 tilts per 16x16 maze).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from robomaze.maze import Maze, TabularModel, directions, tilt_model
from robomaze.maze.tilt import AXIS_DIRECTIONS, move_distributions

from .scene import IcubBoardWorld

MODELS = ("mdp", "sampled", "reachable")
# A twin's look at a corner tie against the tie's fitted distribution: the
# replanner's one-look prior (`robomaze.agents.maze.ReplanningPolicy`).
TIE_PRIOR = 0.2


@dataclass
class PlanningModel:
    """A model and how it was made (``samples``: macro tilts run on the twin)."""

    model: TabularModel
    kind: str
    samples: int = 0
    random_sampled: bool = False
    stats: dict = field(default_factory=dict)


def planning_model(maze: Maze, *, kind: str = "reachable", world_kwargs: dict | None = None, samples: int = 1,
                   goal_reward: float = 1.0, step_cost: float = 0.01) -> PlanningModel:
    """The env's five-action model of ``maze`` (see the module docstring).

    ``world_kwargs``: the nominal board and arm (`IcubBoardWorld` keyword arguments);
    ``samples``: per cell and tilt ("sampled") or arrival states per cell ("reachable").
    """
    if kind not in MODELS:
        raise ValueError(f"unknown model {kind!r}: expected one of {MODELS}")
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    exact = tilt_model(maze, action_set="all", goal_reward=goal_reward, step_cost=step_cost)
    if kind == "mdp":
        return PlanningModel(random_axis_model(exact, goal_reward, step_cost), kind)
    twin = IcubBoardWorld(maze, **dict(world_kwargs or {}))
    try:
        if kind == "sampled":
            from robomaze.maze.sampled import sample_model

            model9 = sample_model(twin, action_set="all", samples=samples, goal_reward=goal_reward,
                                  step_cost=step_cost)
            n_free = int((~maze.walls).sum())
            return PlanningModel(random_axis_model(model9, goal_reward, step_cost), kind,
                                 samples=(n_free - 1) * 8 * samples)
        return reachable_model(twin, exact, reach_states=samples, goal_reward=goal_reward, step_cost=step_cost)
    finally:
        twin.close()


def reachable_model(twin: IcubBoardWorld, exact: TabularModel, *, reach_states: int = 1, goal_reward: float = 1.0,
                    step_cost: float = 0.01, tie_prior: float = TIE_PRIOR) -> PlanningModel:
    """The "reachable" model on ``twin`` (its maze); ``exact`` is its 9-action tilt MDP.
    ``tie_prior``: the weight, in twin looks, of the MDP's distribution on a sampled corner tie."""
    if tie_prior < 0:
        raise ValueError(f"tie_prior must be >= 0, got {tie_prior}")
    maze = twin.maze
    goal = tuple(maze.goal)
    diag = directions("diagonal")
    all_dirs = tuple(diag) + AXIS_DIRECTIONS
    observed: dict = {}  # (cell, direction) -> {rest cell: count}
    explored: list = []  # (cell, state) of every arrival state tilted from
    twin.reset()
    arrivals = {tuple(maze.start): 1}
    samples = 0

    def sample(cell, state, d, queue):
        nonlocal samples
        twin.set_state(state)
        res = twin.macro_tilt(d)
        samples += 1
        rest = tuple(int(v) for v in res.rest_cell)
        if exact.index[rest] < 0:
            raise RuntimeError(f"physics left the ball in wall or off-board cell {rest}")
        counts = observed.setdefault((cell, d), {})
        counts[rest] = counts.get(rest, 0) + 1
        # Where a ball rests within its cell changes what the next tilt does:
        # each cell is explored from up to `reach_states` arrival states.
        if arrivals.get(rest, 0) < reach_states:
            arrivals[rest] = arrivals.get(rest, 0) + 1
            queue.append((rest, twin.get_state()))

    def expand(queue, dirs):
        while queue:
            cell, state = queue.popleft()
            if cell == goal:
                continue
            explored.append((cell, state))
            for d in dirs:
                sample(cell, state, d, queue)

    expand(deque([(tuple(maze.start), twin.get_state())]), diag)
    random_sampled = goal not in arrivals
    if random_sampled:
        # No diagonal route in the samples: what can the random tilt reach?
        queue: deque = deque()
        for cell, state in list(explored):
            for d in AXIS_DIRECTIONS:
                sample(cell, state, d, queue)
        expand(queue, all_dirs)
    n = exact.n_states
    # The tilt MDP's distribution of each tilt (a corner tie may split it), NE, NW, SW, SE, N, E, S, W.
    mdp = move_distributions(maze, "all")
    tried = {cell for cell, _ in explored}
    per_sa = []
    for s in range(n):
        cell = tuple(int(v) for v in exact.cells[s])
        dists = []
        for k, d in enumerate(all_dirs):
            counts = observed.get((cell, d))
            if counts:
                total = float(sum(counts.values()))
                seen = {int(exact.index[c2]): n2 / total for c2, n2 in counts.items()}
                if len(mdp[s][k]) > 1:
                    # A corner tie: the nominal twin shows one branch, but which branch a
                    # roll takes turns on deviations the twin does not have (servo error,
                    # friction), so the tie's fitted distribution stays in as a prior.
                    seen = _blend(seen, total, mdp[s][k], tie_prior)
                dists.append(seen)
            elif cell in tried:
                # A cell whose diagonals were sampled but not the random tilt: the
                # planner does not count on an untried move (the MDP's axis rolls would
                # lead it into cells whose optimistic MDP routes physics never checked).
                dists.append({s: 1.0})
            else:
                dists.append(mdp[s][k])
        per_sa.append([_mix(dists[len(diag):])] + dists[:len(diag)])
    return PlanningModel(_tabular(per_sa, exact, goal_reward, step_cost), "reachable", samples=samples,
                         random_sampled=random_sampled)


def _blend(seen: dict, n: float, prior: dict, weight: float) -> dict:
    """``n`` looks at a move (``seen``: their frequencies) with ``prior`` counted as ``weight`` looks."""
    out = {s2: p * n / (n + weight) for s2, p in seen.items()}
    for s2, p in prior.items():
        out[s2] = out.get(s2, 0.0) + p * weight / (n + weight)
    return out


def _mix(dists: list[dict]) -> dict:
    """The uniform mixture of successor distributions (the random tilt's draw)."""
    out: dict = {}
    for dist in dists:
        for s2, p in dist.items():
            out[s2] = out.get(s2, 0.0) + p / len(dists)
    return out


def _tabular(per_sa: list[list[dict]], like: TabularModel, goal_reward: float, step_cost: float) -> TabularModel:
    """A `TabularModel` from per-(state, action) successor distributions, on ``like``'s states."""
    n, na = len(per_sa), len(per_sa[0])
    width = max(len(d) for row in per_sa for d in row)
    succ = np.zeros((n, na, width), dtype=np.int64)
    prob = np.zeros((n, na, width))
    for s in range(n):
        for a in range(na):
            succ[s, a, :] = s  # padding entries carry zero probability
            for j, (s2, p) in enumerate(sorted(per_sa[s][a].items())):
                succ[s, a, j], prob[s, a, j] = s2, p
    terminal = like.terminal.copy()
    reward = np.where(terminal[succ], goal_reward, -step_cost)
    g = np.flatnonzero(terminal)
    succ[g] = g[:, None, None]
    reward[g] = 0.0
    return TabularModel(succ=succ, prob=prob, reward=reward, terminal=terminal, cells=like.cells, index=like.index)


def random_axis_model(model9: TabularModel, goal_reward: float, step_cost: float) -> TabularModel:
    """The env's five actions from a model of all eight tilts (actions 1..8: NE, NW, SW, SE, N, E, S, W):
    1..4 as they are, 0 the uniform mixture of the four axis tilts (the env's random tilt)."""
    n = model9.n_states
    per_sa = []
    for s in range(n):
        dists = []
        for a in range(1, 9):
            dist: dict = {}
            for s2, p in zip(model9.succ[s, a], model9.prob[s, a]):
                if p > 0:
                    dist[int(s2)] = dist.get(int(s2), 0.0) + float(p)
            dists.append(dist)
        per_sa.append([_mix(dists[4:])] + dists[:4])
    return _tabular(per_sa, model9, goal_reward, step_cost)


__all__ = ["MODELS", "PlanningModel", "planning_model", "random_axis_model", "reachable_model"]
