"""The camera agent: plans and acts on what the vision pipeline reads from pixel frames.

`CameraAgent` sees only a BallMaze env's pixel observations (no ``info``, no
state); `camera_episode` runs one episode of it, `state_episode` the state
version for comparison (both used by ``robomaze solve --world physics
--observe camera`` and ``scripts/vision_solve_compare.py``).
"""

from __future__ import annotations

import numpy as np

from robomaze.maze import Maze
from robomaze.vision import BoardNotFoundError, VisionError, VisionPipeline, VisionResult
from robomaze.vision.geometry import BoardLayout, CameraModel


def block_size(grid: np.ndarray) -> int:
    """The largest k > 1 dividing the grid's size such that every aligned k x k block
    is uniform (all wall or all free), else 1."""
    n = grid.shape[0]
    if grid.shape[1] != n:
        return 1
    for k in range(n // 2, 1, -1):
        if n % k:
            continue
        blocks = grid.reshape(n // k, k, n // k, k)
        if np.array_equal(blocks.all(axis=(1, 3)), blocks.any(axis=(1, 3))):
            return k
    return 1


class CameraAgent:
    """Plans and acts only on what the pipeline sees in the env's pixel observations.

    At reset: offline analysis of the first frame (the ball on the board: the four
    largest blob-shaped red regions are still the markers, the ball being about
    half a marker's area), the extracted `Maze`, a refusal if it is not solvable
    under tilt dynamics (the thesis: no path, the robot does not begin), and a
    policy planned on the tilt MDP of the *extracted* grid. Each step: online
    analysis gives the ball's cell, the policy its action. ``info`` and the env's
    state are never read. Calibration it does use: the board's geometry (marker
    and maze positions, heights) and the camera's field of view.

    Planning grid: if the extracted n x n grid is made of k x k blocks of equal
    cells (a 16-cell maze read at 32 is, k = 2), the maze's own cells are those
    blocks and the agent plans on the n/k grid, where the tilt MDP describes the
    board (a 2-cell-wide corridor of the 32 grid lets a diagonal tilt stop
    half-way, and the goal pocket is one 32-cell of the 16-cell pad: measured,
    planning at 32 solved 10 of 20 mazes the state agent solves). The ball's
    cell is then its position divided by k. Nothing here reads the maze's size:
    k comes from the extracted grid alone (k = 1 when no block structure shows).
    """

    def __init__(self, grid: int = 32, *, agent: str = "value-iteration", budget: int | None = None, seed: int = 0,
                 layout: BoardLayout | None = None, camera: CameraModel | None = None, model_fn=None):
        self.pipe = VisionPipeline(grid, layout=layout, camera=camera)
        self.model_fn = model_fn  # maze -> TabularModel; default: the exact tilt MDP of the extracted maze
        self.agent, self.budget, self.seed = agent, budget, seed
        self.policy = None
        self.maze: Maze | None = None
        self.block = 1
        self.refused = False

    def start(self, frame: np.ndarray) -> None:
        from robomaze.agents.maze import plan
        from robomaze.maze import solvable, tilt_model

        res = self.pipe.analyse_offline(frame)
        now = self.pipe.analyse_online(frame)
        self.block = block_size(res.grid)
        k = self.block
        grid = res.grid[::k, ::k]
        try:
            maze = Maze(grid, (res.start[0] // k, res.start[1] // k), (res.goal[0] // k, res.goal[1] // k),
                        name=f"vision-{grid.shape[0]}")
        except ValueError as exc:
            raise BoardNotFoundError(f"the extracted grid is not a valid maze: {exc}") from exc
        start = self._free_cell(now)
        if start != maze.goal and start != maze.start:
            maze = maze.with_cells(start=start)
        self.maze = maze
        self.refused = not solvable(maze)
        if self.refused:
            self.policy = None
            return
        model = tilt_model(maze) if self.model_fn is None else self.model_fn(maze)
        self.policy = plan(model, maze, self.agent, budget=self.budget, seed=self.seed)

    def _free_cell(self, now: VisionResult) -> tuple[int, int]:
        """The ball's cell on the planning grid; if that is a wall, the nearest free cell to the ball."""
        k = self.block
        grid = now.grid[::k, ::k]
        row, col = now.ball_position[0] / k, now.ball_position[1] / k
        cell = (min(grid.shape[0] - 1, max(0, int(np.floor(row)))), min(grid.shape[1] - 1, max(0, int(np.floor(col)))))
        if not grid[cell]:
            return cell
        free = np.argwhere(~grid)
        d = np.hypot(free[:, 0] + 0.5 - row, free[:, 1] + 0.5 - col)
        r, c = free[int(np.argmin(d))]
        return int(r), int(c)

    def act(self, frame: np.ndarray) -> int:
        if self.policy is None:
            raise RuntimeError("the agent refused (or was not started): no action")
        cell = self._free_cell(self.pipe.analyse_online(frame))
        return int(self.policy(cell))


def simulated_model_fn(env):
    """The thesis's route to a model: build a simulated board of the *extracted* maze
    (a fresh BallMaze env of it, same settings) and take the model the env would
    plan on (``model=`` of the env: the exact tilt MDP, or one measured in physics).
    Only the extracted maze goes in; nothing of the observed env's state."""
    import gymnasium as gym

    inner = env.unwrapped
    kind = getattr(inner, "model_kind", "mdp")

    def build(maze: Maze):
        sim = gym.make("robomaze/BallMaze-v0", layout=maze, model=kind).unwrapped
        try:
            sim.reset(seed=0)
            return sim.tabular_model()
        finally:
            sim.close()

    return build


def camera_episode(env, *, seed: int, grid: int = 32, agent: str = "value-iteration", budget: int | None = None
                   ) -> dict:
    """One episode of a `CameraAgent` on a pixel-observation BallMaze env; ``info`` is only reported."""
    obs, info = env.reset(seed=seed)
    world = env.unwrapped.world
    fovy = float(world.model.cam_fovy[world.model.camera(env.unwrapped.camera).id])
    h, w = obs.shape[:2]
    cam = CameraAgent(grid, agent=agent, budget=budget, seed=seed, layout=BoardLayout.from_board_geometry(world.geo),
                      camera=CameraModel.from_fovy(fovy, w, h), model_fn=simulated_model_fn(env))
    row = {"solvable": bool(info["solvable"]), "optimal_moves": info["optimal_moves"], "refused": False,
           "solved": False, "moves": 0, "vision_failure": None, "actions": []}
    try:
        cam.start(obs)
    except VisionError as exc:
        row.update(vision_failure=exc.reason, message=str(exc), refused=True)
        return row
    row["planning_grid"] = list(cam.maze.shape)
    if cam.refused:
        row["refused"] = True
        return row
    done = False
    while not done:
        try:
            a = cam.act(obs)
        except VisionError as exc:
            row.update(vision_failure=exc.reason, message=str(exc))
            break
        obs, _, term, trunc, info = env.step(a)
        row["actions"].append(a)
        row["moves"] += 1
        row["solved"] = bool(term)
        done = term or trunc
    return row


def state_episode(env, *, seed: int, agent: str = "value-iteration", budget: int | None = None) -> dict:
    """The state version, for comparison: plan on the env's exact tilt MDP, act on obs['ball']."""
    from robomaze.agents.maze import plan

    obs, info = env.reset(seed=seed)
    inner = env.unwrapped
    row = {"solvable": bool(info["solvable"]), "optimal_moves": info["optimal_moves"], "refused": False,
           "solved": False, "moves": 0}
    if not inner.solvable:
        row["refused"] = True
        return row
    policy = plan(inner.tabular_model(), inner.maze, agent, budget=budget, seed=seed)
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(policy.act(obs))
        row["moves"] += 1
        row["solved"] = bool(term)
        done = term or trunc
    return row


__all__ = ["CameraAgent", "block_size", "camera_episode", "simulated_model_fn", "state_episode"]
