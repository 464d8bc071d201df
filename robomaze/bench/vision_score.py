"""Scoring the vision pipeline against the simulator's truth: `robomaze vision-eval`'s figures.

`evaluate` draws N scenes (`robomaze.maze.camera_scenes.MujocoScenes`, or
`robomaze.vision.synth.SyntheticScenes`), runs the pipeline on each (offline
on the board without the ball, online with it), and `summarize` turns the
per-scene rows into the JSON figures.

Which scenes count where:

* *readable*: every marker wholly in view and none hidden. ``read_rate`` is
  the share of readable scenes the pipeline read (did not refuse); the
  accuracies (``cell_accuracy``, ``exact_grid_rate``, ``ball_cell_accuracy``,
  ``start_goal_accuracy``, ``connectivity_preserved``) are over the readable
  scenes with a refused scene counted as wrong (0).
* *hidden marker*: must be refused (``hidden_reported_rate``); a grid read
  anyway and wrong is ``hidden_wrong_grid``.
* *marker out of view* (cut by the frame edge): likewise
  ``out_of_view_reported_rate`` and ``out_of_view_wrong_grid``.
* ``read_wrong_grid``: readable scenes read (not refused) whose grid is not
  exact: the errors the pipeline did not notice.
* timings are over the scenes read (``online_ms_median`` the median of each
  scene's warm median).
"""

from __future__ import annotations

import os
import time
from collections import Counter

import numpy as np

from robomaze.maze import KINDS, generate
from robomaze.vision import VisionError, VisionPipeline
from robomaze.vision.fusion import fuse
from robomaze.vision.conditions import NAMES as CONDITION_NAMES
from robomaze.vision.pipeline import MAX_VIEW_DEG
from robomaze.vision.scene import RenderedScene

FRAME_SIZE = (640, 480)
SINGLE_VIEW_KEYS = ("read_rate", "cell_accuracy", "exact_grid_rate", "ball_cell_accuracy", "start_goal_accuracy",
                    "readable_failures", "read_wrong_grid")
RENDERERS = ("mujoco", "synthetic")


def truth_cell(maze_rc: tuple[float, float], maze_shape: tuple[int, int], n: int) -> tuple[int, int]:
    """The n-grid cell holding a point given in maze-cell units."""
    return (min(n - 1, int(np.floor(maze_rc[0] * n / maze_shape[0]))),
            min(n - 1, int(np.floor(maze_rc[1] * n / maze_shape[1]))))


def pad_correct(cell: tuple[int, int], truth: tuple[int, int], maze_shape: tuple[int, int], n: int) -> bool:
    """A pad read at n-grid ``cell`` is right if that cell's centre lies in the true maze cell."""
    return (int(np.floor((cell[0] + 0.5) * maze_shape[0] / n)), int(np.floor((cell[1] + 0.5) * maze_shape[1] / n))
            ) == tuple(truth)


# Refusals that ask for another view: ``--reread tilt`` tilts the board towards the camera
# and reads the scene again (what the iCub does; see envs/maze/vision.md).
REREAD_REASONS = ("view_oblique", "pad_hidden", "grid_unverifiable", "grid_inconsistent", "grid_uncertain")
REREADS = ("none", "tilt")
# The re-read's tilts (degrees, and the turn of their direction away from straight towards the
# camera), tried in turn while the views read so far leave the board undecided: the mount's
# 10 degrees towards the camera first; then turned 45 degrees either way (a corridor along the
# new line of sight shows its floor; session 3: two pads hidden from straight on were seen so);
# then 5 degrees straight on (the near edge rises less towards the camera: a marker that left
# the frame may stay in).
REREAD_TILTS_DEG = ((10.0, 0.0), (10.0, 45.0), (10.0, -45.0), (5.0, 0.0))
OUT_OF_VIEW = ("board_out_of_view", "markers_missing")


def score_scene(scene: RenderedScene, n: int, *, repeats: int = 5, reread: str = "none",
                max_view_deg: float | None = MAX_VIEW_DEG, refuse_uncertain: bool = True,
                reread_ball: bool = True, pipeline_options: dict | None = None) -> dict:
    """Run the pipeline on one scene; a row of per-scene figures.

    ``refuse_uncertain``: a cell whose vote is unclear refuses the view
    (``grid_uncertain``) rather than being guessed.

    ``reread="tilt"``: a refusal in `REREAD_REASONS` makes the scene re-rendered
    with the board tilted towards the camera (``scene.reread(tilt_deg=10)``, then
    the further tilts of `REREAD_TILTS_DEG` while undecided) and read again; every view's evidence (per-cell vote
    margins, pads seen) is fused (`robomaze.vision.fusion.fuse`), and the ball is
    read in the last view. With ``reread_ball`` a ball not found (``ball_missing``:
    hidden behind a wall from this camera) also asks for the next tilt, the grid
    fused over the views so far. The row keeps the first view's refusal as
    ``first_failure``, counts the views read (``views``) and is scored on the
    fused reading. Readability stays the first view's. ``pipeline_options``:
    extra `VisionPipeline` keywords (``face_band``, ``snap_blocks``)."""
    if reread not in REREADS:
        raise ValueError(f"unknown reread {reread!r}: expected one of {', '.join(REREADS)}")
    opts = dict(max_view_deg=max_view_deg, refuse_uncertain=refuse_uncertain, **(pipeline_options or {}))
    row, pipe = _read_offline(scene, n, **opts)
    row.update(hidden_marker=scene.hidden_marker, markers_in_view=bool(scene.markers_in_view),
               conditions=scene.conditions)
    evidence = [row["_evidence"]] if row.get("_evidence") is not None else []
    row.pop("_evidence", None)
    can = reread == "tilt" and scene.reread is not None
    if row["failure"] is None:
        row = _score_online(row, pipe, scene, n, repeats=repeats)
        if not (can and reread_ball and row["failure"] == "ball_missing"):
            row.update(reread=False, views=1)
            return row
    elif not (can and row["failure"] in REREAD_REASONS):
        row.update(reread=False, views=1)
        return row
    first = row
    views, again = 1, first
    for tilt, turn in REREAD_TILTS_DEG:
        view = scene.reread(tilt_deg=tilt, turn_deg=turn) if turn else scene.reread(tilt_deg=tilt)
        again, pipe = _read_offline(view, n, **opts)
        views += 1
        again.update(reread_tilt_deg=tilt, reread_turn_deg=turn)
        if again.get("_evidence") is not None:
            evidence.append(again["_evidence"])
        again.pop("_evidence", None)
        if again["failure"] in OUT_OF_VIEW or not evidence:
            continue
        try:
            fused = fuse(evidence)
        except VisionError as exc:
            again.update(failure=exc.reason, message=str(exc))
            continue
        pipe.adopt(fused)
        again.update(failure=None, fused=len(evidence) > 1)
        again = _score_online(again, pipe, view, n, repeats=repeats)
        if reread_ball and again["failure"] == "ball_missing":
            continue
        break
    again.update(hidden_marker=first["hidden_marker"], markers_in_view=first["markers_in_view"],
                 conditions=first["conditions"], first_failure=first["failure"], reread=True,
                 view_deg_first=first.get("view_deg"), views=views, views_with_evidence=len(evidence))
    return again


def _read_offline(scene: RenderedScene, n: int, *, max_view_deg: float | None, refuse_uncertain: bool, **options):
    """One view's offline reading: (row, pipeline); the row's ``_evidence`` is what the view
    said about the grid (also when it refused for a pad or an unclear cell)."""
    pipe = VisionPipeline(n, layout=scene.layout, camera=scene.camera, max_view_deg=max_view_deg,
                          refuse_uncertain=refuse_uncertain, **options)
    row: dict = {"maze": scene.maze.name, "size": int(scene.maze.shape[0])}
    t0 = time.perf_counter()
    try:
        res = pipe.analyse_offline(scene.offline)
    except VisionError as exc:
        row.update(failure=exc.reason, message=str(exc), view_deg=pipe.view_deg,
                   offline_ms=1e3 * (time.perf_counter() - t0), _evidence=getattr(exc, "evidence", None))
        return row, pipe
    row.update(failure=None, view_deg=pipe.view_deg, offline_ms=1e3 * (time.perf_counter() - t0),
               _evidence=res.evidence)
    return row, pipe


def _score_online(row: dict, pipe: VisionPipeline, scene: RenderedScene, n: int, *, repeats: int) -> dict:
    """Read the ball in ``scene``'s online frame with the pipeline's offline reading, and
    score both against the truth."""
    res = pipe.offline
    truth = scene.maze.rasterize(n)
    try:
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


def _readable(r: dict) -> bool:
    return r["hidden_marker"] is None and r.get("markers_in_view", True)


def summarize(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["failure"] is None and r["hidden_marker"] is None]
    hidden = [r for r in rows if r["hidden_marker"] is not None]
    readable = [r for r in rows if _readable(r)]
    out_of_view = [r for r in rows if r["hidden_marker"] is None and not r.get("markers_in_view", True)]
    read = [r for r in readable if r["failure"] is None]

    def acc(key):  # over readable scenes; a refused one counts as wrong
        return float(np.mean([float(r[key]) if r["failure"] is None else 0.0 for r in readable])) if readable else None

    def mean(key, rs=read):  # over the rows that have the figure (a fused reading's last view may have refused)
        vals = [float(r[key]) for r in rs if r.get(key) is not None]
        return float(np.mean(vals)) if vals else None

    def pct(key, q, rs=ok):
        vals = [r[key] for r in rs if r.get(key) is not None]
        return float(np.percentile(vals, q)) if vals else None
    plain = [r for r in rows if r["hidden_marker"] is None]

    def wrong(rs):
        return sum(1 for r in rs if r["failure"] is None and not r.get("exact_grid", False))

    return {
        "n": len(rows),
        "n_hidden_marker": len(hidden),
        "n_read": len(ok),
        "n_readable": len(readable),
        "n_out_of_view": len(out_of_view),
        "read_rate": (len(read) / len(readable)) if readable else None,
        "cell_accuracy": acc("cell_accuracy"),
        "exact_grid_rate": acc("exact_grid"),
        "connectivity_preserved": acc("connectivity_preserved"),
        "ball_cell_accuracy": acc("ball_cell_ok"),
        "ball_error_cells_mean": mean("ball_error_cells"),
        "ball_error_cells_max": max((r["ball_error_cells"] for r in read), default=None),
        "hough_confirmed_rate": mean("ball_confirmed"),
        "start_goal_accuracy": acc("start_goal_ok"),
        "offline_ms": mean("offline_ms", ok),
        "online_ms": mean("online_ms", ok),
        "online_ms_median": pct("online_ms", 50),
        "online_ms_p95": pct("online_ms", 95),
        "online_cpu_ms": mean("online_cpu_ms", ok),
        "failures": dict(Counter(r["failure"] for r in plain if r["failure"] is not None)),
        "readable_failures": dict(Counter(r["failure"] for r in readable if r["failure"] is not None)),
        # Read without a refusal, yet not the true grid: the silent errors.
        "read_wrong_grid": wrong(readable),
        "hidden_reported_rate": (sum(r["failure"] is not None for r in hidden) / len(hidden)) if hidden else None,
        "hidden_wrong_grid": wrong(hidden),
        "hidden_failures": dict(Counter(r["failure"] for r in hidden if r["failure"] is not None)),
        "out_of_view_reported_rate": (sum(r["failure"] is not None for r in out_of_view) / len(out_of_view))
        if out_of_view else None,
        "out_of_view_wrong_grid": wrong(out_of_view),
        "n_reread": sum(1 for r in rows if r.get("reread")),
        # Views read per scene (1 = the first view only), and scenes whose reading fused several.
        "views": dict(sorted(Counter(int(r.get("views", 1)) for r in rows).items())),
        "n_fused": sum(1 for r in rows if r.get("fused")),
    }


def single_view(rows: list[dict]) -> list[dict]:
    """The rows as the first view alone read them: a re-read scene is its first refusal."""
    out = []
    for r in rows:
        if r.get("reread"):
            first, view = r["first_failure"], r.get("view_deg_first")
            r = {k: v for k, v in r.items() if k in ("maze", "size", "hidden_marker", "markers_in_view",
                                                     "conditions", "index")}
            r = dict(r, failure=first, reread=False, view_deg=view)
        out.append(r)
    return out


def parse_sizes(size) -> tuple[int, ...]:
    """``16``, ``"16,32"`` or a sequence -> a tuple of maze sizes (cycled over scenes)."""
    if isinstance(size, str):
        try:
            sizes = tuple(int(s) for s in size.split(",") if s.strip())
        except ValueError:
            raise ValueError(f"--size must be integers separated by commas, got {size!r}") from None
    elif isinstance(size, int):
        sizes = (size,)
    else:
        sizes = tuple(int(s) for s in size)
    if not sizes or any(s < 7 for s in sizes):
        raise ValueError(f"--size must be maze sizes >= 7, got {size!r}")
    return sizes


def make_source(renderer: str, camera: str, conditions):
    if renderer == "mujoco":
        from robomaze.maze.camera_scenes import MujocoScenes

        return MujocoScenes(camera=camera, conditions=conditions)
    if renderer == "synthetic":
        from robomaze.vision.synth import SyntheticScenes

        return SyntheticScenes(conditions)
    raise ValueError(f"unknown renderer {renderer!r}: expected one of {', '.join(RENDERERS)}")


def evaluate(*, scenes: int, seed: int, grid: int = 32, size=(16, 32), kind: str = "all", layouts=None,
             jitter_deg: float | None = None, hide_marker_rate: float = 0.0, renderer: str = "mujoco",
             camera: str = "eye", conditions: str = "real", progress=None, source=None, on_row=None,
             reread: str = "none", max_view_deg: float | None = MAX_VIEW_DEG,
             refuse_uncertain: bool = True, start: int = 0) -> tuple[dict, list[dict]]:
    """N scenes scored; (summary, rows). ``jitter_deg`` None: the conditions' own
    (8° real, 5° clean); ``source`` overrides the scene maker (the figure script);
    ``on_row(row)`` sees each scene's row as soon as it is scored. ``start``: score
    scenes ``start .. start + scenes - 1`` of the seed's sequence, the earlier ones
    drawn but not rendered (``source.skip``), so a long run goes in resumable chunks
    whose rows are those of one run."""
    from robomaze.maze.camera_scenes import CAMERA_NAMES

    if scenes < 1:
        raise ValueError(f"--scenes must be >= 1, got {scenes}")
    if start < 0:
        raise ValueError(f"--start must be >= 0, got {start}")
    if jitter_deg is not None and jitter_deg < 0:
        raise ValueError(f"--camera-jitter must be >= 0 degrees, got {jitter_deg}")
    if not 0.0 <= hide_marker_rate <= 1.0:
        raise ValueError(f"--hide-marker-rate must lie in [0, 1], got {hide_marker_rate}")
    if kind != "all" and kind not in KINDS:
        raise ValueError(f"unknown maze kind {kind!r}: expected 'all' or one of {KINDS}")
    if camera not in CAMERA_NAMES:
        raise ValueError(f"unknown camera {camera!r}: expected one of {', '.join(CAMERA_NAMES)}")
    if isinstance(conditions, str) and conditions not in CONDITION_NAMES:
        raise ValueError(f"unknown conditions {conditions!r}: expected one of {', '.join(CONDITION_NAMES)}")
    if max_view_deg is not None and not 0.0 < max_view_deg <= 90.0:
        raise ValueError(f"--max-view-deg must lie in (0, 90] degrees, got {max_view_deg}")
    if reread not in REREADS:
        raise ValueError(f"unknown --reread {reread!r}: expected one of {', '.join(REREADS)}")
    sizes = parse_sizes(size)
    if source is None:
        source = make_source(renderer, camera, conditions)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 4]))
    if start and not hasattr(source, "skip"):
        raise ValueError(f"--start needs a scene maker that can skip scenes (the MuJoCo renderer), not {renderer!r}")
    rows = []
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]

    def maze_at(i):
        if layouts:
            return layouts[i % len(layouts)]
        k = KINDS[i % len(KINDS)] if kind == "all" else kind
        return generate(sizes[i % len(sizes)], kind=k, seed=seed * 100_003 + i)

    for i in range(start):
        hide = bool(rng.random() < hide_marker_rate)
        source.skip(maze_at(i), rng, jitter_deg=jitter_deg, hide_marker=hide)
    for i in range(start, start + scenes):
        maze = maze_at(i)
        hide = bool(rng.random() < hide_marker_rate)
        scene = source.render(maze, rng, jitter_deg=jitter_deg, hide_marker=hide)
        row = score_scene(scene, grid, reread=reread, max_view_deg=max_view_deg, refuse_uncertain=refuse_uncertain)
        row["index"] = i
        rows.append(row)
        if on_row is not None:
            on_row(row)
        if progress is not None:
            progress(i + 1 - start, scenes)
    summary = summarize(rows)
    if reread != "none":
        first = summarize(single_view(rows))
        summary["single_view"] = {k: first[k] for k in SINGLE_VIEW_KEYS}
    summary.update(start=start, reread=reread, max_view_deg=max_view_deg, refuse_uncertain=refuse_uncertain, grid=grid, seed=seed, camera_jitter_deg=jitter_deg, renderer=renderer,
                   camera=camera if renderer == "mujoco" else "synthetic",
                   conditions=conditions if isinstance(conditions, str) else conditions.name,
                   sizes=list(sizes) if not layouts else None,
                   hide_marker_rate=hide_marker_rate, frame=f"{FRAME_SIZE[0]}x{FRAME_SIZE[1]}",
                   wall_time_s=round(time.perf_counter() - t0, 2),
                   load_average=[round(load0, 2), round(os.getloadavg()[0], 2)], cpus=os.cpu_count())
    return summary, rows


__all__ = ["FRAME_SIZE", "REREAD_REASONS", "REREADS", "evaluate", "single_view", "make_source", "pad_correct", "parse_sizes", "score_scene", "summarize",
           "truth_cell"]
