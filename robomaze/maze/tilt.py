"""The thesis's tilt MDP: the control space and where the ball comes to rest.

Control space (thesis, chapter 4): ``U = {0, 1, 2, 3, 4}``, 0 a random tilt and
1..4 a wrist tilt towards north-east, north-west, south-west and south-east.
Optionally the four axis tilts N, E, S, W follow as actions 5..8.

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

* The goal is a pocket: the ball is captured the moment it enters the goal cell,
  even mid-roll.
* Each move strictly increases ``-dr*r - dc*c``, so every roll ends.

Stochastic variant: with probability ``slip`` the executed tilt is replaced by a
tilt drawn uniformly from the action set's directions (it may be the same one).
Action 0 always draws uniformly from those directions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import Cell, Maze

# (d_row, d_col) of each tilt; index = action id.
DIAGONAL_DIRECTIONS = ((-1, 1), (-1, -1), (1, -1), (1, 1))  # NE, NW, SW, SE
AXIS_DIRECTIONS = ((-1, 0), (0, 1), (1, 0), (0, -1))  # N, E, S, W
ACTION_NAMES = ("random", "NE", "NW", "SW", "SE", "N", "E", "S", "W")
ACTION_SETS = {"diagonal": 5, "all": 9}


def directions(action_set: str = "diagonal") -> tuple[tuple[int, int], ...]:
    if action_set == "diagonal":
        return DIAGONAL_DIRECTIONS
    if action_set == "all":
        return DIAGONAL_DIRECTIONS + AXIS_DIRECTIONS
    raise ValueError(f"unknown action_set {action_set!r}: expected one of {sorted(ACTION_SETS)}")


def roll(maze: Maze, cell: Cell, direction: tuple[int, int]) -> tuple[Cell, list[Cell], bool]:
    """Roll one ball from ``cell`` under a sustained tilt.

    Returns ``(rest_cell, cells_visited, captured)``; ``captured`` means the ball
    entered the goal pocket (then ``rest_cell`` is the goal).
    """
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
    while True:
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


def roll_all(walls: np.ndarray, goal: Cell, direction: tuple[int, int]) -> np.ndarray:
    """Vectorised `roll` from every cell at once: returns the rest cell, shape (H, W, 2).

    Wall cells map to themselves. Agrees with `roll` cell for cell (tested).
    """
    h, w = walls.shape
    pad = np.ones((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = walls
    rr, cc = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    r = rr.ravel().copy()
    c = cc.ravel().copy()
    active = ~walls.ravel() & ~((r == goal[0]) & (c == goal[1]))
    last_h = np.zeros_like(active)  # True when the previous orthogonal move was horizontal
    dr, dc = direction
    gr, gc = goal
    for _ in range(h + w + 2):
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
        at_goal = (r[idx] == gr) & (c[idx] == gc)
        active[idx] = moved & ~at_goal
    return np.stack([r.reshape(h, w), c.reshape(h, w)], axis=-1)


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


def action_mixture(n_actions: int, n_dirs: int, slip: float) -> np.ndarray:
    """``M[a, k]``: probability that action ``a`` executes direction ``k``."""
    if not 0.0 <= slip <= 1.0:
        raise ValueError(f"slip must lie in [0, 1], got {slip}")
    m = np.zeros((n_actions, n_dirs))
    m[0, :] = 1.0 / n_dirs
    for a in range(1, n_actions):
        m[a, a - 1] = 1.0 - slip
        m[a, :] += slip / n_dirs
    return m


def rest_table(maze: Maze, action_set: str = "diagonal") -> np.ndarray:
    """Deterministic rest cell for every cell and direction, shape (D, H, W, 2)."""
    return np.stack([roll_all(maze.walls, maze.goal, d) for d in directions(action_set)])


def tilt_model(maze: Maze, *, action_set: str = "diagonal", slip: float = 0.0,
               goal_reward: float = 1.0, step_cost: float = 0.01) -> TabularModel:
    """The exact transition model of the tilt MDP over every free cell."""
    dirs = directions(action_set)
    n_actions = len(dirs) + 1
    index = np.full(maze.shape, -1, dtype=np.int64)
    free = np.argwhere(~maze.walls)
    index[free[:, 0], free[:, 1]] = np.arange(len(free))
    rest = rest_table(maze, action_set)  # (D, H, W, 2)
    det = index[rest[:, free[:, 0], free[:, 1], 0], rest[:, free[:, 0], free[:, 1], 1]].T  # (S, D)
    mix = action_mixture(n_actions, len(dirs), slip)
    n_states = len(free)
    succ = np.broadcast_to(det[:, None, :], (n_states, n_actions, len(dirs))).copy()
    prob = np.broadcast_to(mix[None], (n_states, n_actions, len(dirs))).copy()
    terminal = np.zeros(n_states, dtype=bool)
    terminal[index[maze.goal]] = True
    reward = np.where(terminal[succ], goal_reward, -step_cost)
    # Absorbing goal: it stays put and earns nothing.
    g = index[maze.goal]
    succ[g] = g
    reward[g] = 0.0
    return TabularModel(succ=succ, prob=prob, reward=reward, terminal=terminal,
                        cells=free, index=index)


def _tilt_graph(maze: Maze, action_set: str) -> tuple[np.ndarray, np.ndarray]:
    rest = rest_table(maze, action_set)
    h, w = maze.shape
    flat = rest[..., 0] * w + rest[..., 1]  # (D, H, W)
    return flat.reshape(flat.shape[0], -1), ~maze.walls.ravel()


def moves_to_goal(maze: Maze, *, action_set: str = "diagonal") -> np.ndarray:
    """Fewest deterministic tilts from every cell into the goal, shape (H, W); -1 = never.

    One reverse breadth-first search over the rest-state graph; the goal is 0.
    """
    succ, free = _tilt_graph(maze, action_set)
    h, w = maze.shape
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


def optimal_moves(maze: Maze, *, action_set: str = "diagonal") -> int | None:
    """The fewest deterministic tilts from start to goal (BFS over rest states), or None."""
    d = int(moves_to_goal(maze, action_set=action_set)[maze.start])
    return d if d >= 0 else None


def can_reach_goal(maze: Maze, *, action_set: str = "diagonal") -> np.ndarray:
    """Boolean (H, W): from which free cells some sequence of tilts captures the ball."""
    return moves_to_goal(maze, action_set=action_set) >= 0


def solvable(maze: Maze, *, action_set: str = "diagonal") -> bool:
    """True when some sequence of tilts takes the ball from start into the goal."""
    return optimal_moves(maze, action_set=action_set) is not None
