"""The thesis's sample-based transition model, estimated on the physical board.

The thesis learns in a simulated maze whose transitions come either from a rule
(the tilt MDP, `robomaze.maze.tilt`) or from samples of the real board. Here the
"real board" is the MuJoCo world of `robomaze.maze.physics`: for every free cell
and tilt the ball is dropped at a jittered point of the cell, the macro tilt is
run, and the resting cells are counted. The counts become a
`robomaze.maze.TabularModel` that `robomaze.agents.tabular.value_iteration`
plans on like the exact one.

`agreement` measures how often physics ends a macro tilt in the cell the tilt
MDP predicts.
"""

from __future__ import annotations

import numpy as np

from .layout import Maze
from .physics import BallMazeWorld
from .tilt import TabularModel, action_mixture, directions, roll


def _start_point(world: BallMazeWorld, cell, jitter: float, rng: np.random.Generator) -> np.ndarray:
    centre = world.geo.cell_center(cell)
    # Keep the ball wholly inside its cell so it never starts touching a wall.
    room = max(0.0, 0.5 * world.geo.cell - world.geo.ball_radius - 1e-4)
    return centre + rng.uniform(-1.0, 1.0, size=2) * min(jitter * world.geo.cell, room)


def physical_rest(world: BallMazeWorld, cell, direction, *, jitter: float = 0.0,
                  rng: np.random.Generator | None = None):
    """Run one macro tilt from ``cell`` (ball at rest, board level); returns the `MacroResult`."""
    rng = np.random.default_rng(0) if rng is None else rng
    world.reset(ball_xy=_start_point(world, cell, jitter, rng))
    return world.macro_tilt(direction)


def sample_model(world: BallMazeWorld, *, action_set: str = "diagonal", samples: int = 1, jitter: float = 0.2,
                 seed: int = 0, goal_reward: float = 1.0, step_cost: float = 0.01) -> TabularModel:
    """Estimate the tilt transition model of ``world.maze`` from ``samples`` physics runs per (cell, tilt).

    Action 0 (the random tilt) mixes the directions uniformly, as in `tilt_model`.
    """
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    if not 0.0 <= jitter <= 0.5:
        raise ValueError(f"jitter must lie in [0, 0.5] cells, got {jitter}")
    maze: Maze = world.maze
    dirs = directions(action_set)
    rng = np.random.default_rng(seed)
    index = np.full(maze.shape, -1, dtype=np.int64)
    free = np.argwhere(~maze.walls)
    index[free[:, 0], free[:, 1]] = np.arange(len(free))
    n, nd = len(free), len(dirs)
    g = int(index[maze.goal])
    # counts[s][k] -> {successor: count}
    counts: list[list[dict[int, int]]] = [[{} for _ in range(nd)] for _ in range(n)]
    for s, (r, c) in enumerate(free):
        for k, d in enumerate(dirs):
            if s == g:
                counts[s][k][g] = samples
                continue
            for _ in range(samples):
                res = physical_rest(world, (int(r), int(c)), d, jitter=jitter, rng=rng)
                s2 = int(index[res.rest_cell]) if 0 <= res.rest_cell[0] < maze.shape[0] and \
                    0 <= res.rest_cell[1] < maze.shape[1] else -1
                if s2 < 0:
                    raise RuntimeError(f"physics left the ball in wall or off-board cell {res.rest_cell} "
                                       f"after tilting {d} from {(int(r), int(c))}")
                counts[s][k][s2] = counts[s][k].get(s2, 0) + 1
    mix = action_mixture(nd + 1, nd, 0.0)
    per_sa: list[list[dict[int, float]]] = []
    width = 1
    for s in range(n):
        row = []
        for a in range(nd + 1):
            dist: dict[int, float] = {}
            for k in range(nd):
                if mix[a, k] == 0.0:
                    continue
                for s2, cnt in counts[s][k].items():
                    dist[s2] = dist.get(s2, 0.0) + mix[a, k] * cnt / samples
            row.append(dist)
            width = max(width, len(dist))
        per_sa.append(row)
    succ = np.zeros((n, nd + 1, width), dtype=np.int64)
    prob = np.zeros((n, nd + 1, width))
    for s in range(n):
        for a in range(nd + 1):
            items = sorted(per_sa[s][a].items())
            succ[s, a, :] = s  # padding entries carry zero probability
            for j, (s2, p) in enumerate(items):
                succ[s, a, j], prob[s, a, j] = s2, p
    terminal = np.zeros(n, dtype=bool)
    terminal[g] = True
    reward = np.where(terminal[succ], goal_reward, -step_cost)
    succ[g] = g
    reward[g] = 0.0
    return TabularModel(succ=succ, prob=prob, reward=reward, terminal=terminal, cells=free, index=index)


def agreement(world: BallMazeWorld, *, action_set: str = "diagonal", jitter: float = 0.0, seed: int = 0,
              cells=None) -> dict:
    """Fraction of macro tilts whose physical rest cell equals the tilt MDP's.

    Runs every free non-goal cell (or the given ``cells``) under every tilt.
    Returns ``{"n", "agree", "fraction", "captured_mismatch", "disagreements"}``
    where a disagreement is ``(cell, direction, mdp_rest, physics_rest)``.
    """
    maze = world.maze
    rng = np.random.default_rng(seed)
    if cells is None:
        cells = [tuple(int(v) for v in p) for p in np.argwhere(~maze.walls) if tuple(p) != maze.goal]
    n = agree = cap_mismatch = 0
    bad = []
    for cell in cells:
        for d in directions(action_set):
            expected, _, captured = roll(maze, cell, d)
            res = physical_rest(world, cell, d, jitter=jitter, rng=rng)
            n += 1
            if res.rest_cell == expected:
                agree += 1
            else:
                bad.append((cell, d, expected, res.rest_cell))
            cap_mismatch += int(res.captured != captured)
    return {"n": n, "agree": agree, "fraction": agree / n if n else None, "captured_mismatch": cap_mismatch,
            "disagreements": bad}


def reachable_model(world: BallMazeWorld, *, action_set: str = "diagonal", goal_reward: float = 1.0,
                    step_cost: float = 0.01, max_states: int | None = None) -> TabularModel:
    """The tilt MDP with every transition the ball can physically make from the start measured in physics.

    A breadth-first search over physical rest states: from the start (and then
    from each pose where the ball came to rest) every tilt is run once in
    ``world``; the resulting rest cell replaces the MDP's prediction for that
    cell. Cells the ball never physically reaches keep the MDP rule. Physics is
    deterministic, so one sample per reached state is the sample-based model
    on the states that matter, at a fraction of `sample_model`'s cost.
    """
    from .tilt import tilt_model

    maze = world.maze
    dirs = directions(action_set)
    base = tilt_model(maze, action_set=action_set, goal_reward=goal_reward, step_cost=step_cost)
    index = base.index
    det = base.succ[:, 1, :].copy()  # with slip 0, action a >= 1 lists direction k's successor at k
    pose = {maze.start: world.geo.cell_center(maze.start)}
    queue = [maze.start]
    limit = len(base.cells) if max_states is None else int(max_states)
    explored = 0
    while queue and explored < limit:
        cell = queue.pop(0)
        explored += 1
        s = int(index[cell])
        for k, d in enumerate(dirs):
            world.reset(ball_xy=pose[cell])
            res = world.macro_tilt(d)
            s2 = int(index[res.rest_cell])
            if s2 < 0:
                raise RuntimeError(f"physics left the ball in wall cell {res.rest_cell}")
            det[s, k] = s2
            if not res.captured and res.rest_cell not in pose:
                pose[res.rest_cell] = world.ball_xy
                queue.append(res.rest_cell)
    world.reset()
    n, na = base.succ.shape[:2]
    succ = np.broadcast_to(det[:, None, :], (n, na, len(dirs))).copy()
    g = int(index[maze.goal])
    reward = np.where(base.terminal[succ], goal_reward, -step_cost)
    succ[g] = g
    reward[g] = 0.0
    return TabularModel(succ=succ, prob=base.prob.copy(), reward=reward, terminal=base.terminal.copy(),
                        cells=base.cells, index=index)
