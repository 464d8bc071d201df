"""The ball maze's one control space and the tilt MDP: where the ball comes to rest.

The control space is defined here once; every world of the family (TiltMaze-v0,
BallMaze-v0, IcubMaze-v0), every model (`tilt_model`, `robomaze.maze.sampled`),
`solvable` and `optimal_moves` read it from this module.

Actions (one list; an action set is a prefix of it):

====  ======  ===================================================  ===========
 id   name    move                                                  sets
====  ======  ===================================================  ===========
 0    random  a sustained *axis* tilt N, E, S or W, drawn uniformly  all three
 1-4  NE NW   sustained diagonal tilts (the thesis's four)           all three
      SW SE
 5-8  N E     sustained axis tilts                                   all, pulse
      S W
 9-12 pN pE   axis *pulses*: tilt briefly, level; the ball rolls at  pulse
      pS pW   most `PULSE_CELLS` cells and stops mid-corridor
====  ======  ===================================================  ===========

``action_set="diagonal"`` (5 actions, the default) is the thesis's control
space ``U = {0, 1, 2, 3, 4}``; ``"all"`` has 9, ``"pulse"`` 13.

Why action 0 is a random **axis** tilt. The thesis says only "0 is a random
action". A random *diagonal* would be a coin flip among moves the agent already
has, so no planner would ever choose it; a random axis tilt gives the robot a
move the four diagonals lack (a straight roll along a corridor), at the price
of not knowing which one. Since "optimal" is now the optimal policy's
*expected* number of tilts (`optimal_moves`, an exact stochastic-shortest-path
solve on this MDP), a planner that bets on the random tilt is measured against
an optimum that may bet too: moves-over-optimal can no longer drop below 1 by
luck against a deterministic optimum. The iCub world already drew axis tilts;
now all three worlds do. ``slip`` (grid world) replaces the chosen action by
action 0 with probability ``slip``.

The rolling rule (one macro action = tilt, wait until the ball rests, level):

* Cells outside the grid count as walls. North is row - 1, east is col + 1.
* Axis tilt: the ball rolls cell by cell in that direction until the next cell is
  a wall.
* Diagonal tilt ``(dr, dc)``: from cell ``(r, c)`` look at the vertical neighbour
  ``V = (r+dr, c)``, the horizontal one ``H = (r, c+dc)`` and the diagonal one
  ``D = (r+dr, c+dc)``:

  - V, H and D free: move diagonally to D;
  - only V free (H is a wall): slide along that wall to V; only H free: slide to H;
  - V and H free but D a wall (the ball meets a wall corner head on): keep the
    direction of the previous orthogonal move, or move vertically if the ball has
    not moved orthogonally yet (a documented tie-break; physics may disagree,
    which is what the sample-based model of `robomaze.maze.sampled` is for);
  - V and H both walls: the ball rests, in a corner, as the thesis says. A ball
    never squeezes diagonally between two touching wall cells and never cuts the
    corner of a wall cell.

* Pulse: the axis roll, cut after `PULSE_CELLS` cells (the rule fitted to the
  MuJoCo board, `robomaze.maze.pulse`, where its agreement is measured).
* The goal is a pocket: the ball is captured the moment it enters the goal cell,
  even mid-roll.
* Each move strictly increases ``-dr*r - dc*c``, so every roll ends.

Solvable and optimal. With action 0 stochastic, "solvable" means some policy
reaches the goal with probability 1 (`solvable`, `can_reach_goal`), and
`optimal_moves` is the optimal policy's expected number of tilts from the start
(`expected_moves`: the states that can reach the goal almost surely, then
policy iteration with exact linear solves; a float, None when not solvable).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

from .layout import Cell, Maze

# (d_row, d_col) of each tilt.
DIAGONAL_DIRECTIONS = ((-1, 1), (-1, -1), (1, -1), (1, 1))  # NE, NW, SW, SE
AXIS_DIRECTIONS = ((-1, 0), (0, 1), (1, 0), (0, -1))  # N, E, S, W
# The ball rolls at most this many cells under a pulse (fitted to the MuJoCo
# board by robomaze.maze.pulse; agreement measured there and on the maze page).
PULSE_CELLS = 1


class Move(NamedTuple):
    """One primitive move of the board: a direction and how far the ball may roll.

    ``cells`` is None for a sustained tilt (roll until rest) and the roll's cap
    for a pulse.
    """

    direction: tuple[int, int]
    cells: int | None = None

    @property
    def pulse(self) -> bool:
        return self.cells is not None


SUSTAINED_DIAGONAL = tuple(Move(d) for d in DIAGONAL_DIRECTIONS)
SUSTAINED_AXIS = tuple(Move(d) for d in AXIS_DIRECTIONS)
PULSES = tuple(Move(d, PULSE_CELLS) for d in AXIS_DIRECTIONS)
# Action 0 draws uniformly from these (see the module docstring for why).
RANDOM_MOVES = SUSTAINED_AXIS
# Action a >= 1 executes MOVES[a - 1].
MOVES = SUSTAINED_DIAGONAL + SUSTAINED_AXIS + PULSES
ACTION_NAMES = ("random", "NE", "NW", "SW", "SE", "N", "E", "S", "W", "pN", "pE", "pS", "pW")
ACTION_SETS = {"diagonal": 5, "all": 9, "pulse": 13}


def _check_set(action_set: str) -> int:
    try:
        return ACTION_SETS[action_set]
    except (KeyError, TypeError):
        raise ValueError(f"unknown action_set {action_set!r}: expected one of {sorted(ACTION_SETS)}") from None


def moves(action_set: str = "diagonal") -> tuple[Move, ...]:
    """The moves of actions 1..n of ``action_set`` (index k is action k + 1)."""
    return MOVES[: _check_set(action_set) - 1]


def directions(action_set: str = "diagonal") -> tuple[tuple[int, int], ...]:
    """The directions of actions 1..n (a pulse lists its axis direction)."""
    return tuple(m.direction for m in moves(action_set))


def n_actions(action_set: str = "diagonal") -> int:
    return _check_set(action_set)


def draw_move(action: int, action_set: str, rng: np.random.Generator, slip: float = 0.0) -> tuple[Move, str]:
    """The move an action executes, and its name: action 0 (or a slip) draws a random axis tilt."""
    n = _check_set(action_set)
    a = int(action)
    if not 0 <= a < n:
        raise ValueError(f"action {action!r} is not in action set {action_set!r} (0..{n - 1})")
    if a == 0 or (slip > 0.0 and rng.random() < slip):
        k = int(rng.integers(len(RANDOM_MOVES)))
        return RANDOM_MOVES[k], ACTION_NAMES[1 + MOVES.index(RANDOM_MOVES[k])]
    return MOVES[a - 1], ACTION_NAMES[a]


def roll(maze: Maze, cell: Cell, direction, max_cells: int | None = None) -> tuple[Cell, list[Cell], bool]:
    """Roll one ball from ``cell`` under a sustained tilt (or a pulse: at most ``max_cells`` cells).

    ``direction`` may be a `Move` (its cap is used). Returns ``(rest_cell,
    cells_visited, captured)``; ``captured`` means the ball entered the goal
    pocket (then ``rest_cell`` is the goal).
    """
    if isinstance(direction, Move):
        direction, max_cells = direction.direction, direction.cells
    walls = maze.walls
    h, w = walls.shape
    dr, dc = direction

    def free(r: int, c: int) -> bool:
        return 0 <= r < h and 0 <= c < w and not walls[r, c]

    r, c = cell
    path = [(r, c)]
    if (r, c) == maze.goal:
        return (r, c), path, True
    last = None  # "v" or "h": the previous orthogonal move
    while max_cells is None or len(path) <= max_cells:
        v = dr != 0 and free(r + dr, c)
        hz = dc != 0 and free(r, c + dc)
        if dr != 0 and dc != 0:
            if v and hz and free(r + dr, c + dc):
                r, c = r + dr, c + dc
            elif v and hz:
                if last == "h":
                    c += dc
                else:
                    r += dr
                    last = "v"
            elif v:
                r += dr
                last = "v"
            elif hz:
                c += dc
                last = "h"
            else:
                break
        elif v:
            r += dr
        elif hz:
            c += dc
        else:
            break
        path.append((r, c))
        if (r, c) == maze.goal:
            return (r, c), path, True
    return (r, c), path, False


def roll_all(walls: np.ndarray, goal: Cell, direction, max_cells: int | None = None) -> np.ndarray:
    """Vectorised `roll` from every cell at once: returns the rest cell, shape (H, W, 2).

    Wall cells map to themselves. Agrees with `roll` cell for cell (tested).
    """
    return _roll_all(walls, goal, direction, max_cells)


def _roll_all(walls: np.ndarray, goal: Cell, direction, max_cells: int | None = None,
              visited: np.ndarray | None = None) -> np.ndarray:
    """`roll_all`'s loop; with ``visited`` (H*W, H*W) it also marks the flat cells each roll passes."""
    if isinstance(direction, Move):
        direction, max_cells = direction.direction, direction.cells
    h, w = walls.shape
    pad = np.ones((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = walls
    rr, cc = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    r = rr.ravel().copy()
    c = cc.ravel().copy()
    active = ~walls.ravel() & ~((r == goal[0]) & (c == goal[1]))
    if visited is not None:
        start = np.flatnonzero(~walls.ravel())
        visited[start, start] = True
    last_h = np.zeros_like(active)  # True when the previous orthogonal move was horizontal
    dr, dc = direction
    gr, gc = goal
    for _ in range(h + w + 2 if max_cells is None else int(max_cells)):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        ri, ci = r[idx], c[idx]
        v = (~pad[ri + 1 + dr, ci + 1]) if dr != 0 else np.zeros(idx.size, bool)
        hz = (~pad[ri + 1, ci + 1 + dc]) if dc != 0 else np.zeros(idx.size, bool)
        if dr != 0 and dc != 0:
            d = ~pad[ri + 1 + dr, ci + 1 + dc]
            diag = v & hz & d
            tie = v & hz & ~d
            go_h = (hz & ~v) | (tie & last_h[idx])
            go_v = (v & ~hz) | (tie & ~last_h[idx])
            move_r = np.where(diag | go_v, dr, 0)
            move_c = np.where(diag | go_h, dc, 0)
            last_h[idx] = np.where(go_h, True, np.where(go_v, False, last_h[idx]))
        else:
            move_r = np.where(v, dr, 0)
            move_c = np.where(hz, dc, 0)
        moved = (move_r != 0) | (move_c != 0)
        r[idx] = ri + move_r
        c[idx] = ci + move_c
        if visited is not None:
            visited[idx[moved], r[idx[moved]] * w + c[idx[moved]]] = True
        at_goal = (r[idx] == gr) & (c[idx] == gc)
        active[idx] = moved & ~at_goal
    return np.stack([r.reshape(h, w), c.reshape(h, w)], axis=-1)


def roll_all_visits(walls: np.ndarray, direction) -> tuple[np.ndarray, np.ndarray]:
    """Goal-free `roll_all` that also records the cells each roll passes: ``(rest, visited)``.

    ``rest`` (H, W, 2) is where the ball rests with no goal pocket on the board;
    ``visited[i, j]`` says the roll from flat cell ``i`` passes flat cell ``j``
    (start and rest included). A goal only cuts a roll short (the ball is
    captured where it enters the pocket), so the rest cell for a goal ``g`` is
    ``g`` where ``visited[:, g]`` and ``rest`` elsewhere (`rest_for_goal`); the
    generator uses this to try many goals on one layout for the price of one roll.
    """
    h, w = walls.shape
    visited = np.zeros((h * w, h * w), dtype=bool)
    rest = _roll_all(walls, (-1, -1), direction, visited=visited)  # no cell is the goal
    return rest, visited


def goal_free_rolls(walls: np.ndarray, action_set: str = "diagonal") -> list[tuple[np.ndarray, np.ndarray]]:
    """`roll_all_visits` for every primitive move of ``action_set`` (the order of `rest_table`)."""
    return [roll_all_visits(walls, mv) for mv in primitive_moves(action_set)]


def tilt_model_for_goal(walls: np.ndarray, goal: Cell, rolls, *, action_set: str = "diagonal",
                        slip: float = 0.0, goal_reward: float = 1.0, step_cost: float = 0.01) -> TabularModel:
    """`tilt_model` of the layout ``walls`` with goal ``goal``, from `goal_free_rolls` (identical; tested)."""
    h, w = walls.shape
    index = np.full(walls.shape, -1, dtype=np.int64)
    free = np.argwhere(~walls)
    index[free[:, 0], free[:, 1]] = np.arange(len(free))
    flat = free[:, 0] * w + free[:, 1]
    g = int(goal[0]) * w + int(goal[1])
    det = np.empty((len(free), len(rolls)), dtype=np.int64)
    for k, (rest, visited) in enumerate(rolls):
        to = index[rest[free[:, 0], free[:, 1], 0], rest[free[:, 0], free[:, 1], 1]]
        det[:, k] = np.where(visited[flat, g], index[goal], to)
    return model_from_moves(det, action_mixture(action_set, slip), free, index, int(index[goal]),
                            goal_reward=goal_reward, step_cost=step_cost)


@dataclass
class TabularModel:
    """A finite MDP over the free cells of a maze.

    ``succ[s, a, k]`` is a successor state index with probability ``prob[s, a, k]``
    and reward ``reward[s, a, k]``; ``terminal[s]`` marks absorbing states (the
    goal). ``cells[s]`` is the ``(row, col)`` of state ``s`` and ``index[row, col]``
    its state index (-1 on walls). Both exact models (`tilt_model`) and models
    estimated from physics samples use this type.
    """

    succ: np.ndarray
    prob: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray
    cells: np.ndarray
    index: np.ndarray

    @property
    def n_states(self) -> int:
        return int(self.succ.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.succ.shape[1])

    def state(self, cell: Cell) -> int:
        s = int(self.index[cell])
        if s < 0:
            raise ValueError(f"cell {tuple(cell)} is a wall, not a state of this model")
        return s

    def sample(self, s: int, a: int, rng: np.random.Generator) -> tuple[int, float, bool]:
        p = self.prob[s, a]
        k = int(rng.choice(p.size, p=p)) if p.size > 1 else 0
        s2 = int(self.succ[s, a, k])
        return s2, float(self.reward[s, a, k]), bool(self.terminal[s2])


def primitive_moves(action_set: str = "diagonal") -> tuple[Move, ...]:
    """Every move an action of ``action_set`` may execute: its own moves, then any
    of action 0's axis tilts the set does not already hold."""
    own = moves(action_set)
    return own + tuple(m for m in RANDOM_MOVES if m not in own)


def action_mixture(action_set: str = "diagonal", slip: float = 0.0) -> np.ndarray:
    """``M[a, k]``: probability that action ``a`` executes ``primitive_moves(action_set)[k]``.

    Action 0 draws uniformly from the axis tilts; any other action executes its
    move, or, with probability ``slip``, action 0's draw instead.
    """
    if not 0.0 <= slip <= 1.0:
        raise ValueError(f"slip must lie in [0, 1], got {slip}")
    prims = primitive_moves(action_set)
    n = n_actions(action_set)
    rand = np.zeros(len(prims))
    for mv in RANDOM_MOVES:
        rand[prims.index(mv)] += 1.0 / len(RANDOM_MOVES)
    m = np.zeros((n, len(prims)))
    m[0] = rand
    for a in range(1, n):
        m[a, a - 1] = 1.0 - slip
        m[a] += slip * rand
    return m


def rest_table(maze: Maze, action_set: str = "diagonal") -> np.ndarray:
    """Deterministic rest cell for every cell and primitive move, shape (K, H, W, 2)."""
    return np.stack([roll_all(maze.walls, maze.goal, mv) for mv in primitive_moves(action_set)])


def model_from_moves(det: np.ndarray, mix: np.ndarray, cells: np.ndarray, index: np.ndarray, goal_state: int, *,
                     goal_reward: float = 1.0, step_cost: float = 0.01) -> TabularModel:
    """A `TabularModel` from per-move successors ``det[s, k]`` (or distributions) and the action mixture.

    ``det`` is (S, K) of successor states (deterministic moves), or a list over
    states of lists over moves of ``{successor: probability}`` dicts (measured
    moves). Successors of one action that coincide are merged.
    """
    n_states, n_act = len(cells), mix.shape[0]
    if isinstance(det, np.ndarray):
        # Deterministic moves, vectorised: every move is listed (zero weight where unused).
        k = det.shape[1]
        succ = np.broadcast_to(det[:, None, :], (n_states, n_act, k)).copy()
        prob = np.broadcast_to(mix[None], (n_states, n_act, k)).copy()
        return _finish(succ, prob, cells, index, goal_state, goal_reward, step_cost)
    per_sa: list[list[dict[int, float]]] = []
    width = 1
    for s in range(n_states):
        row = []
        for a in range(n_act):
            dist: dict[int, float] = {}
            for k in np.flatnonzero(mix[a] > 0):
                outcome = det[s][k]
                items = outcome.items() if isinstance(outcome, dict) else ((int(outcome), 1.0),)
                for s2, p in items:
                    dist[int(s2)] = dist.get(int(s2), 0.0) + float(mix[a, k]) * float(p)
            row.append(dist)
            width = max(width, len(dist))
        per_sa.append(row)
    succ = np.zeros((n_states, n_act, width), dtype=np.int64)
    prob = np.zeros((n_states, n_act, width))
    for s in range(n_states):
        for a in range(n_act):
            succ[s, a, :] = s  # padding entries carry zero probability
            for j, (s2, p) in enumerate(sorted(per_sa[s][a].items())):
                succ[s, a, j], prob[s, a, j] = s2, p
    return _finish(succ, prob, cells, index, goal_state, goal_reward, step_cost)


def _finish(succ, prob, cells, index, goal_state, goal_reward, step_cost) -> TabularModel:
    n_states = len(cells)
    terminal = np.zeros(n_states, dtype=bool)
    terminal[goal_state] = True
    reward = np.where(terminal[succ], goal_reward, -step_cost)
    # Absorbing goal: it stays put and earns nothing.
    succ[goal_state] = goal_state
    prob[goal_state] = 0.0
    prob[goal_state, :, 0] = 1.0
    reward[goal_state] = 0.0
    return TabularModel(succ=succ, prob=prob, reward=reward, terminal=terminal, cells=cells, index=index)


def state_index(maze: Maze) -> tuple[np.ndarray, np.ndarray]:
    """``(cells, index)``: the free cells in row-major order and the (H, W) map cell -> state (-1 on walls)."""
    index = np.full(maze.shape, -1, dtype=np.int64)
    free = np.argwhere(~maze.walls)
    index[free[:, 0], free[:, 1]] = np.arange(len(free))
    return free, index


def tilt_model(maze: Maze, *, action_set: str = "diagonal", slip: float = 0.0,
               goal_reward: float = 1.0, step_cost: float = 0.01) -> TabularModel:
    """The exact transition model of the tilt MDP over every free cell."""
    free, index = state_index(maze)
    rest = rest_table(maze, action_set)  # (K, H, W, 2)
    det = index[rest[:, free[:, 0], free[:, 1], 0], rest[:, free[:, 0], free[:, 1], 1]].T  # (S, K)
    return model_from_moves(det, action_mixture(action_set, slip), free, index, int(index[maze.goal]),
                            goal_reward=goal_reward, step_cost=step_cost)


def almost_sure_states(model: TabularModel) -> tuple[np.ndarray, np.ndarray]:
    """``(ok, allowed)``: states from which some policy reaches a terminal state with probability 1,
    and the (state, action) pairs that never leave that set.

    The classic fixed point: drop the states that cannot reach the goal, forbid
    every action that may lead to a dropped state, repeat.
    """
    succ, prob, term = model.succ, model.prob, model.terminal
    live = prob > 0
    ok = np.ones(model.n_states, dtype=bool)
    while True:
        allowed = np.all(ok[succ] | ~live, axis=2)
        reach = term.copy()
        while True:
            hits = allowed & np.any(live & reach[succ], axis=2)
            new = reach | (ok & hits.any(axis=1))
            if (new == reach).all():
                break
            reach = new
        if (reach == ok).all():
            return ok, allowed
        ok = reach


def expected_moves_model(model: TabularModel, *, max_iters: int = 200) -> np.ndarray:
    """The optimal policy's expected number of moves to a terminal state, per state (inf: not almost sure).

    Stochastic shortest path with unit cost per move, solved exactly: a proper
    policy from the attractor construction of `almost_sure_states`, then policy
    iteration with a linear solve per evaluation.
    """
    succ, prob, term = model.succ, model.prob, model.terminal
    ok, allowed = almost_sure_states(model)
    n = model.n_states
    value = np.full(n, np.inf)
    value[term] = 0.0
    todo = ok & ~term
    if not todo.any():
        return value
    live = prob > 0
    # Proper initial policy: the action that first reached the growing goal set.
    policy = np.full(n, -1, dtype=np.int64)
    reach = term.copy()
    while True:
        hits = allowed & np.any(live & reach[succ], axis=2)
        fresh = ok & ~reach & hits.any(axis=1)
        if not fresh.any():
            break
        policy[fresh] = np.argmax(hits[fresh], axis=1)
        reach |= fresh
    states = np.flatnonzero(todo)
    pos = np.full(n, -1, dtype=np.int64)
    pos[states] = np.arange(states.size)
    for _ in range(max_iters):
        # Evaluate: V = 1 + P_pi V on the non-terminal almost-sure states (sparse solve).
        sp = succ[states, policy[states]]
        pp = prob[states, policy[states]]
        col = pos[sp]
        rows = np.repeat(np.arange(states.size), sp.shape[1]).reshape(sp.shape)
        keep = (col >= 0) & (pp > 0)
        mat = sparse.identity(states.size, format="csr") - sparse.csr_matrix(
            (pp[keep], (rows[keep], col[keep])), shape=(states.size, states.size))
        v = np.atleast_1d(spsolve(mat.tocsc(), np.ones(states.size)))
        value[states] = v
        # Improve, over allowed actions only; keep the current action on ties.
        vs = np.where(np.isfinite(value), value, 0.0)
        q = 1.0 + (prob * vs[succ]).sum(axis=2)
        q = np.where(allowed, q, np.inf)[states]
        cur = q[np.arange(states.size), policy[states]]
        best = q.argmin(axis=1)
        better = q[np.arange(states.size), best] < cur - 1e-9 * np.maximum(1.0, cur)
        if not better.any():
            return value
        policy[states[better]] = best[better]
    raise RuntimeError(f"policy iteration did not converge in {max_iters} iterations")


def greedy_policy(model: TabularModel, value: np.ndarray) -> np.ndarray:
    """The action minimising expected moves under ``value`` (from `expected_moves_model`), -1 where none is safe."""
    ok, allowed = almost_sure_states(model)
    vs = np.where(np.isfinite(value), value, 0.0)
    q = np.where(allowed, 1.0 + (model.prob * vs[model.succ]).sum(axis=2), np.inf)
    pol = q.argmin(axis=1)
    pol[~ok | model.terminal] = -1
    return pol


def finish_probability(model: TabularModel, policy: np.ndarray, steps: int) -> np.ndarray:
    """``F[t, s]``: probability that ``policy`` reaches a terminal state from ``s`` within ``t`` moves, t = 0..steps."""
    n = model.n_states
    f = np.zeros((steps + 1, n))
    f[0] = model.terminal
    idx = np.flatnonzero(policy >= 0)
    sp = model.succ[idx, policy[idx]]
    pp = model.prob[idx, policy[idx]]
    for t in range(1, steps + 1):
        f[t] = model.terminal
        f[t, idx] = (pp * f[t - 1][sp]).sum(axis=1)
    return f


def expected_moves(maze: Maze, *, action_set: str = "diagonal", slip: float = 0.0) -> np.ndarray:
    """Optimal expected tilts from every cell into the goal, shape (H, W); inf where the
    goal is not reachable with probability 1, NaN on walls; 0 at the goal."""
    model = tilt_model(maze, action_set=action_set, slip=slip)
    out = np.full(maze.shape, np.nan)
    out[model.cells[:, 0], model.cells[:, 1]] = expected_moves_model(model)
    return out


def moves_to_goal(maze: Maze, *, action_set: str = "diagonal") -> np.ndarray:
    """Fewest tilts from every cell into the goal with the deterministic actions 1..n only
    (action 0 left out), shape (H, W); -1 = never. A reverse BFS over rest states."""
    rest = np.stack([roll_all(maze.walls, maze.goal, mv) for mv in moves(action_set)])
    h, w = maze.shape
    succ = (rest[..., 0] * w + rest[..., 1]).reshape(rest.shape[0], -1)
    free = ~maze.walls.ravel()
    n = h * w
    goal = maze.goal[0] * w + maze.goal[1]
    src = np.tile(np.arange(n), succ.shape[0])
    dst = succ.ravel()
    keep = free[src] & (src != dst)
    src, dst = src[keep], dst[keep]
    order = np.argsort(dst, kind="stable")
    src, dst = src[order], dst[order]
    bounds = np.searchsorted(dst, np.arange(n + 1))
    dist = np.full(n, -1, dtype=np.int64)
    dist[goal] = 0
    frontier = np.array([goal])
    d = 0
    while frontier.size:
        d += 1
        preds = np.concatenate([src[bounds[t]:bounds[t + 1]] for t in frontier])
        preds = np.unique(preds[dist[preds] < 0])
        dist[preds] = d
        frontier = preds
    return dist.reshape(h, w)


def optimal_moves(maze: Maze, *, action_set: str = "diagonal", slip: float = 0.0) -> float | None:
    """The optimal policy's expected number of tilts from start to goal, or None when no
    policy reaches the goal with probability 1."""
    v = float(expected_moves(maze, action_set=action_set, slip=slip)[maze.start])
    return round(v, 9) if np.isfinite(v) else None


def can_reach_goal(maze: Maze, *, action_set: str = "diagonal", slip: float = 0.0) -> np.ndarray:
    """Boolean (H, W): from which free cells some policy captures the ball with probability 1."""
    return np.isfinite(np.nan_to_num(expected_moves(maze, action_set=action_set, slip=slip), nan=np.inf))


def solvable(maze: Maze, *, action_set: str = "diagonal", slip: float = 0.0) -> bool:
    """True when some policy takes the ball from start into the goal with probability 1."""
    return optimal_moves(maze, action_set=action_set, slip=slip) is not None


def step_limit(optimal: float | None, maze: Maze | None = None) -> int:
    """Every maze world's truncation: 3x the maze's optimal expected tilts, rounded up, at
    least 10. With no optimum (the tilt MDP cannot solve it), 3x the grid path's length
    in cells (a pulse moves the ball at least one cell), at least 10; 100 without a path."""
    if optimal is not None:
        return max(10, int(np.ceil(3.0 * float(optimal) - 1e-9)))
    if maze is not None:
        d = int(maze.bfs_distances()[maze.goal])
        if d >= 0:
            return max(10, 3 * d)
    return 100
