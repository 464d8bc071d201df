"""`robomaze vision` and `robomaze vision-eval`: the vision pipeline on images and on rendered scenes.

``vision-eval`` renders N scenes of the MuJoCo board (`robomaze.maze.physics`)
from its ``top`` camera, with the camera pose, the lighting, the sensor noise
and the ball's position drawn per scene from ``--seed``, runs the pipeline
(offline on the empty board, online with the ball) and compares with the
simulator's ground truth. ``--renderer synthetic`` uses the NumPy/OpenCV board
of `robomaze.vision.synth` instead (no OpenGL needed).
"""

from __future__ import annotations

import json
import os
import time
from collections import Counter
from dataclasses import dataclass

import cv2
import numpy as np

from robomaze.maze import KINDS, Maze, generate, load_layouts
from robomaze.vision import BoardNotFoundError, VisionError, VisionPipeline, VisionResult
from robomaze.vision.geometry import BoardLayout, CameraModel

FRAME_SIZE = (640, 480)
TOP_DISTANCE = 0.46  # m; the world's 0.42 leaves the markers < 1 cm from the frame edge under jitter


# ------------------------------------------------------------------ scenes
@dataclass
class RenderedScene:
    """Frames and ground truth of one evaluation scene."""

    maze: Maze
    offline: np.ndarray
    online: np.ndarray
    ball_grid: tuple[float, float]  # true (row, col) of the ball's centre in maze-cell units
    hidden_marker: int | None
    layout: BoardLayout | None
    camera: CameraModel | None


def _rest_xy(world, rng) -> np.ndarray:
    """A board-frame ball position where a tilt leaves it: in a corner of a free cell
    whose two neighbours in that direction are walls (see `robomaze.vision.synth.rest_positions`)."""
    from robomaze.vision.synth import BoardSpec, rest_positions

    geo = world.geo
    rests = rest_positions(world.maze, BoardSpec(ball_radius_cells=geo.ball_radius / geo.cell))
    row, col = rests[rng.integers(len(rests))]
    h, w = world.maze.shape
    return np.array([(col - w / 2.0) * geo.cell, (h / 2.0 - row) * geo.cell])


class MujocoScenes:
    """Scenes of the MuJoCo board seen by its top camera with randomised pose and lighting.

    Camera: pitch (north-south tilt), yaw (east-west tilt) and roll each within
    ±jitter degrees of straight down (north up), distance within ±jitter % of
    0.46 m, look-at point within ±4 mm. Lighting: sun diffuse 0.35..0.75, ambient 0..0.2, headlight 0.3..0.6,
    sun direction within ~20° of vertical. Sensor: Gaussian noise σ 1..6 grey
    levels. A hidden marker is made fully transparent in both frames.
    """

    def __init__(self, size: tuple[int, int] = FRAME_SIZE, noise: tuple[float, float] = (1.0, 6.0),
                 camera: str = "top"):
        if camera not in ("top", "eye"):
            raise ValueError(f"unknown camera {camera!r}: expected 'top' or 'eye'")
        self.size = size
        self.noise = noise  # sensor noise sigma range, grey levels
        self.camera = camera

    def render(self, maze: Maze, rng: np.random.Generator, *, jitter_deg: float, hide_marker: bool) -> RenderedScene:
        from robomaze.maze.board import MARKER_NAMES
        from robomaze.maze.physics import CAMERAS, MOUNT_HEIGHT, BallMazeWorld

        world = BallMazeWorld(maze)
        try:
            j = float(jitter_deg)
            u = lambda a: float(rng.uniform(-a, a))  # noqa: E731
            # Pitch tilts the view north-south, yaw east-west, roll turns the image. At
            # straight down, MuJoCo's azimuth also turns the image: the tilt direction
            # goes into the azimuth and is taken back out of the roll.
            pitch, yaw, roll = u(j), u(j), u(j)
            lookat = [u(0.004), u(0.004), MOUNT_HEIGHT]
            if self.camera == "top":
                tilt, phi = float(np.hypot(pitch, yaw)), float(np.degrees(np.arctan2(yaw, pitch)))
                world.set_camera_pose("top", lookat=lookat, distance=TOP_DISTANCE * (1 + u(j) / 100),
                                      azimuth=90.0 + phi, elevation=-90.0 + tilt, roll=roll - phi)
            else:  # oblique: the pose jitters about the world's eye camera (elevation -55, 0.48 m)
                az0, el0, d0, r0 = CAMERAS["eye"]
                world.set_camera_pose("eye", lookat=lookat, distance=d0 * (1 + u(j) / 100), azimuth=az0 + yaw,
                                      elevation=el0 + pitch, roll=r0 + roll)
            world.set_lighting(diffuse=float(rng.uniform(0.35, 0.75)), ambient=float(rng.uniform(0.0, 0.2)),
                               headlight=float(rng.uniform(0.3, 0.6)), direction=[u(0.35), u(0.35), -1.0])
            m = world.model
            hidden = int(rng.integers(4)) if hide_marker else None
            if hidden is not None:
                m.geom_rgba[m.geom(MARKER_NAMES[hidden]).id, 3] = 0.0
            world.set_ball(_rest_xy(world, rng))
            ball = m.geom("ball").id
            w, h = self.size
            m.geom_rgba[ball, 3] = 0.0  # offline analysis sees the board without the ball
            off = world.render(self.camera, w, h)
            m.geom_rgba[ball, 3] = 1.0
            on = world.render(self.camera, w, h)
            sigma = float(rng.uniform(*self.noise))
            off, on = (np.clip(f + rng.normal(0, sigma, f.shape), 0, 255).astype(np.uint8) for f in (off, on))
            geo = world.geo
            x, y = world.ball_xy
            hx, hy = geo.half_extent
            ball_grid = ((hy - y) / geo.cell, (x + hx) / geo.cell)
            fovy = float(m.cam_fovy[m.camera(self.camera).id])
            return RenderedScene(maze, off, on, ball_grid, hidden, BoardLayout.from_board_geometry(geo),
                                 CameraModel.from_fovy(fovy, w, h))
        finally:
            world.close()


class SyntheticScenes:
    """Scenes of `robomaze.vision.synth` (flat board, grey border, no renderer)."""

    def render(self, maze: Maze, rng: np.random.Generator, *, jitter_deg: float, hide_marker: bool) -> RenderedScene:
        from robomaze.vision.synth import random_scene

        sc = random_scene(maze, rng, jitter_deg=jitter_deg, hide_marker_rate=1.0 if hide_marker else 0.0)
        off, on = sc.frames()
        return RenderedScene(maze, off, on, sc.ball, sc.hidden_marker, None, None)


# ----------------------------------------------------------------- scoring
def truth_cell(maze_rc: tuple[float, float], maze_shape: tuple[int, int], n: int) -> tuple[int, int]:
    """The n-grid cell holding a point given in maze-cell units."""
    return (min(n - 1, int(np.floor(maze_rc[0] * n / maze_shape[0]))),
            min(n - 1, int(np.floor(maze_rc[1] * n / maze_shape[1]))))


def pad_correct(cell: tuple[int, int], truth: tuple[int, int], maze_shape: tuple[int, int], n: int) -> bool:
    """A pad read at n-grid ``cell`` is right if that cell's centre lies in the true maze cell."""
    return (int(np.floor((cell[0] + 0.5) * maze_shape[0] / n)), int(np.floor((cell[1] + 0.5) * maze_shape[1] / n))
            ) == tuple(truth)


def score_scene(scene: RenderedScene, n: int, *, repeats: int = 5) -> dict:
    """Run the pipeline on one scene; a row of per-scene figures."""
    pipe = VisionPipeline(n, layout=scene.layout, camera=scene.camera)
    row: dict = {"maze": scene.maze.name, "hidden_marker": scene.hidden_marker}
    truth = scene.maze.rasterize(n)
    try:
        t0 = time.perf_counter()
        res = pipe.analyse_offline(scene.offline)
        row["offline_ms"] = 1e3 * (time.perf_counter() - t0)
        # Online analysis runs once per frame in a control loop: time it warm, as the
        # median of a few repeats, in wall-clock and in process CPU time (this
        # machine is shared, so wall-clock figures move with other people's load).
        walls_ms, cpu_ms = [], []
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            now = pipe.analyse_online(scene.online)
            walls_ms.append(1e3 * (time.perf_counter() - t0))
            cpu_ms.append(1e3 * (time.process_time() - c0))
        row["online_ms"] = float(np.median(walls_ms))
        row["online_cpu_ms"] = float(np.median(cpu_ms))
    except VisionError as exc:
        row.update(failure=exc.reason, message=str(exc))
        return row
    row["failure"] = None
    row["cell_accuracy"] = float((res.grid == truth).mean())
    row["exact_grid"] = bool((res.grid == truth).all())
    try:
        seen = res.maze.connected
    except VisionError:
        seen = None
    row["connectivity_preserved"] = seen == scene.maze.connected
    tb = truth_cell(scene.ball_grid, scene.maze.shape, n)
    row["ball_cell_ok"] = now.ball_cell == tb
    row["ball_error_cells"] = float(np.hypot(now.ball_position[0] - scene.ball_grid[0] * n / scene.maze.shape[0],
                                             now.ball_position[1] - scene.ball_grid[1] * n / scene.maze.shape[1]))
    row["ball_confirmed"] = bool(now.ball_confirmed)
    row["start_goal_ok"] = (pad_correct(res.start, scene.maze.start, scene.maze.shape, n)
                            and pad_correct(res.goal, scene.maze.goal, scene.maze.shape, n))
    return row


def summarize(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["failure"] is None and r["hidden_marker"] is None]
    hidden = [r for r in rows if r["hidden_marker"] is not None]
    mean = lambda key, rs=ok: float(np.mean([float(r[key]) for r in rs])) if rs else None  # noqa: E731
    pct = lambda key, q: float(np.percentile([r[key] for r in ok], q)) if ok else None  # noqa: E731
    plain = [r for r in rows if r["hidden_marker"] is None]
    return {
        "n": len(rows),
        "n_hidden_marker": len(hidden),
        "n_read": len(ok),
        "cell_accuracy": mean("cell_accuracy"),
        "exact_grid_rate": mean("exact_grid"),
        "connectivity_preserved": mean("connectivity_preserved"),
        "ball_cell_accuracy": mean("ball_cell_ok"),
        "ball_error_cells_mean": mean("ball_error_cells"),
        "ball_error_cells_max": max((r["ball_error_cells"] for r in ok), default=None),
        "hough_confirmed_rate": mean("ball_confirmed"),
        "start_goal_accuracy": mean("start_goal_ok"),
        "offline_ms": mean("offline_ms"),
        "online_ms": mean("online_ms"),
        "online_ms_median": pct("online_ms", 50),
        "online_ms_p95": pct("online_ms", 95),
        "online_cpu_ms": mean("online_cpu_ms"),
        "failures": dict(Counter(r["failure"] for r in plain if r["failure"] is not None)),
        "hidden_reported_rate": (sum(r["failure"] is not None for r in hidden) / len(hidden)) if hidden else None,
        "hidden_wrong_grid": sum(1 for r in hidden if r["failure"] is None and not r.get("exact_grid", False)),
        "hidden_failures": dict(Counter(r["failure"] for r in hidden if r["failure"] is not None)),
    }


def evaluate(*, scenes: int, seed: int, grid: int = 32, size: int = 16, kind: str = "all", layouts=None,
             jitter_deg: float = 5.0, hide_marker_rate: float = 0.0, renderer: str = "mujoco",
             camera: str = "top", progress=None) -> tuple[dict, list[dict]]:
    if scenes < 1:
        raise ValueError(f"--scenes must be >= 1, got {scenes}")
    if jitter_deg < 0:
        raise ValueError(f"--camera-jitter must be >= 0 degrees, got {jitter_deg}")
    if not 0.0 <= hide_marker_rate <= 1.0:
        raise ValueError(f"--hide-marker-rate must lie in [0, 1], got {hide_marker_rate}")
    if kind != "all" and kind not in KINDS:
        raise ValueError(f"unknown maze kind {kind!r}: expected 'all' or one of {KINDS}")
    if renderer == "mujoco":
        source = MujocoScenes(camera=camera)
    elif renderer == "synthetic":
        source = SyntheticScenes()
    else:
        raise ValueError(f"unknown renderer {renderer!r}: expected 'mujoco' or 'synthetic'")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 4]))
    rows = []
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    for i in range(scenes):
        if layouts:
            maze = layouts[i % len(layouts)]
        else:
            k = KINDS[i % len(KINDS)] if kind == "all" else kind
            maze = generate(size, kind=k, seed=seed * 100_003 + i)
        hide = bool(rng.random() < hide_marker_rate)
        scene = source.render(maze, rng, jitter_deg=jitter_deg, hide_marker=hide)
        row = score_scene(scene, grid)
        row["index"] = i
        rows.append(row)
        if progress is not None:
            progress(i + 1, scenes)
    summary = summarize(rows)
    summary.update(grid=grid, seed=seed, camera_jitter_deg=jitter_deg, renderer=renderer,
                   camera=camera if renderer == "mujoco" else "synthetic",
                   hide_marker_rate=hide_marker_rate, frame=f"{FRAME_SIZE[0]}x{FRAME_SIZE[1]}",
                   wall_time_s=round(time.perf_counter() - t0, 2),
                   load_average=[round(load0, 2), round(os.getloadavg()[0], 2)], cpus=os.cpu_count())
    return summary, rows


def eval_command(args) -> int:
    layouts = load_layouts(args.layouts) if args.layouts else None

    def progress(done, total):
        if not args.json and (done == total or done % max(1, total // 10) == 0):
            print(f"  {done}/{total} scenes", flush=True)

    summary, rows = evaluate(scenes=args.scenes, seed=args.seed, grid=args.grid, size=args.size, kind=args.kind,
                             layouts=layouts, jitter_deg=args.camera_jitter, hide_marker_rate=args.hide_marker_rate,
                             renderer=args.renderer, camera=args.camera, progress=progress)
    if args.rows:
        with open(args.rows, "w") as fh:
            for r in rows:
                fh.write(json.dumps(r) + "\n")
    if args.json:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            print(f"{k:>24}: {v}")
    return 0


# ------------------------------------------------------------------ images
def read_image(path: str) -> np.ndarray:
    """An image file as RGB uint8 (OpenCV reads BGR)."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no such image file: {path}")
    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"{path}: not an image OpenCV can read")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def write_figures(pipe: VisionPipeline, res: VisionResult, out: str, *, online: VisionResult | None = None
                  ) -> list[str]:
    """Figures 11-19 of one reading: the pipeline's panels, then value iteration on
    the extracted maze's tilt MDP (normalised log value, raw and smoothed policy)."""
    from robomaze.agents.tabular import smooth_policy, value_iteration
    from robomaze.maze import tilt_model
    from robomaze.maze.figures import policy_figure, value_figure
    from robomaze.vision.debug import write_debug_figures

    os.makedirs(out, exist_ok=True)
    written = write_debug_figures(pipe, res, out, online=online)
    maze = res.maze
    policy = value_iteration(tilt_model(maze))
    raw = policy.info.get("raw_actions", policy.actions)
    n = res.grid_size
    written.append(value_figure(maze, policy.value, os.path.join(out, "17_value_log.png"),
                                title=f"normalised log value ({n}x{n} extracted grid)"))
    written.append(policy_figure(maze, raw, os.path.join(out, "18_policy_raw.png"), title="raw policy"))
    written.append(policy_figure(maze, smooth_policy(policy).actions, os.path.join(out, "19_policy_smoothed.png"),
                                 title="smoothed policy"))
    return written


def image_command(args) -> int:
    """Read one image, write the thesis's figures 11-19 for it into ``args.out``."""
    frame = read_image(args.image)
    camera = None
    if args.fovy is not None:
        if args.board == "colour":
            raise ValueError("--fovy needs the board's geometry: use --board physics (or auto)")
        camera = CameraModel.from_fovy(args.fovy, frame.shape[1], frame.shape[0])
    use_physics = args.board == "physics" or camera is not None
    pipe = VisionPipeline(args.grid, layout=physics_layout() if use_physics else None, camera=camera,
                          keep_images=True)
    try:
        res = pipe.analyse_offline(frame)
    except BoardNotFoundError:
        if args.board != "auto" or use_physics:
            raise
        pipe = VisionPipeline(args.grid, layout=physics_layout(), keep_images=True)
        res = pipe.analyse_offline(frame)
    online = None
    try:
        online = pipe.analyse_online(frame)
    except VisionError as exc:
        online_note = f"no ball read: {exc}"
    else:
        online_note = f"ball at cell {online.ball_cell} (Hough {'confirmed' if online.ball_confirmed else 'not confirmed'})"
    written = write_figures(pipe, res, args.out, online=online)
    maze = res.maze
    out = {"grid": args.grid, "mode": res.diagnostics["mode"], "start": list(res.start), "goal": list(res.goal), "connected": maze.connected,
           "confidence": round(res.confidence, 4), "ball_cell": list(online.ball_cell) if online else None,
           "figures": written, "note": online_note}
    if args.json:
        print(json.dumps(out))
    else:
        print(maze.to_text(), end="")
        print(f"start {res.start}  goal {res.goal}  {online_note}")
        for p in written:
            print(f"  wrote {p}")
    return 0


def physics_layout() -> BoardLayout:
    """The default MuJoCo board's layout (its proportions do not depend on the maze)."""
    from robomaze.maze.board import board_geometry

    return BoardLayout.from_board_geometry(board_geometry(generate(16, seed=0)))


def add_parsers(sub) -> None:
    """The `vision` and `vision-eval` subcommands (called by robomaze.cli.build_parser)."""
    p = sub.add_parser("vision", help="read a maze board from an image; write the debug figures 11-19")
    p.add_argument("--image", required=True, help="an image file of the board (PNG, JPEG, ...)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG figures")
    p.add_argument("--grid", type=int, default=32, help="grid size n (16, 32 or 50; default 32)")
    p.add_argument("--board", choices=("auto", "physics", "colour"), default="auto",
                   help="where the maze ends: 'physics' = the MuJoCo board's geometry, 'colour' = crop by colour "
                        "(boards with a neutral border), 'auto' = colour, else the MuJoCo geometry (default)")
    p.add_argument("--fovy", type=float, default=None, metavar="DEG",
                   help="the camera's vertical field of view (45 for the MuJoCo cameras): with the board's "
                        "geometry, rectify each height on its own plane")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("vision-eval", help="measure the vision pipeline on rendered scenes")
    p.add_argument("--scenes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--grid", type=int, default=32, help="grid size n (default 32)")
    p.add_argument("--size", type=int, default=16, help="size of the generated mazes (default 16)")
    p.add_argument("--kind", default="all", help=f"generator kind: 'all' (cycle) or one of {', '.join(KINDS)}")
    p.add_argument("--layouts", metavar="DIR", help="use every *.txt layout in DIR (cycled) instead")
    p.add_argument("--camera-jitter", type=float, default=5.0, metavar="DEG",
                   help="camera yaw/pitch/roll within ±DEG, distance within ±DEG %% (default 5)")
    p.add_argument("--hide-marker-rate", type=float, default=0.0, metavar="P",
                   help="probability that a scene hides one corner marker")
    p.add_argument("--renderer", choices=("mujoco", "synthetic"), default="mujoco")
    p.add_argument("--camera", choices=("top", "eye"), default="top",
                   help="MuJoCo camera: 'top' (straight down, default) or 'eye' (oblique, 35 degrees off vertical)")
    p.add_argument("--rows", metavar="FILE.jsonl", help="also write one JSON row per scene")
    p.add_argument("--json", action="store_true")


# ------------------------------------------------------- camera-only solving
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


def solve_camera(args) -> int:
    """`robomaze solve --world physics --observe camera`."""
    import gymnasium as gym

    from robomaze.bench.maze_cli import _maze_for

    if args.world != "physics":
        raise ValueError("--observe camera needs --world physics (the grid world has no camera)")
    maze = _maze_for(args)
    t0 = time.perf_counter()
    env = gym.make("robomaze/BallMaze-v0", layout=maze, obs_mode="pixels", camera="top", width=FRAME_SIZE[0],
                   height=FRAME_SIZE[1])
    row = camera_episode(env, seed=args.seed, grid=args.grid, agent=args.agent, budget=args.budget)
    env.close()
    row.update(world="physics", observe="camera", grid=args.grid, agent=args.agent, seed=args.seed,
               size=list(maze.shape), wall_time_s=round(time.perf_counter() - t0, 2))
    if args.json:
        print(json.dumps(row))
    elif row["vision_failure"]:
        print(f"vision failed ({row['vision_failure']}): {row.get('message', '')}")
    elif row["refused"]:
        print("the extracted maze has no path from start to goal under tilt dynamics: refusing to move")
    else:
        print(f"{'solved' if row['solved'] else 'NOT solved'} in {row['moves']} tilts "
              f"(optimal {row['optimal_moves']}) from camera frames only")
    ok = row["solved"] or (row["refused"] and not row["vision_failure"])
    return 0 if ok else 1
