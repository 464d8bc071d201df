"""The continuous labyrinth (CyberRunner-style): holes, the waypoint path and progress along it.

A labyrinth is a `Maze` plus ``holes``: free cells, never on the shortest
path, never the start or the goal, where the ball falls through the board.

Hole rule (a capture region, not a cutout in the MuJoCo floor): a hole is a
disc of radius ``HOLE_RADIUS_FRAC`` (0.4) cells about its cell's centre. The
ball falls the moment its centre's track, checked on the straight segment of
every 6.25 ms physics step, meets that disc (steps far from every hole, out
of the ball's reach, run as one MuJoCo call: `LabyrinthWorld.advance`). A ball whose centre stays in a
4-neighbour path cell stays at least half a cell from the hole's centre, so
it cannot fall without entering the hole's cell by at least 0.1 cell
(tests/test_labyrinth.py checks both sides of the rim).

Holes are drawn in rendered frames: a dark disc of the capture radius on
the floor, added to each frame's scene only (`LabyrinthWorld._decorate_scene`),
so the physics model, and its step cost, is the plain board's.

The path: the shortest 4-connected path through free cells that avoids the
holes, one waypoint per cell centre, numbered from start (0) to goal; at
every turn the waypoint moves towards the inside of the turn by
``half cell - ball radius`` on each axis, the tightest line the ball's
centre can hold there (it keeps the ball's radius to the walls). Progress is
the arc length of the ball's projection on that polyline, tracked in a
window of segments around the last one so that it never jumps through a
wall to a parallel corridor.

No Gymnasium in here.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

import mujoco
import numpy as np

from .board import BoardGeometry
from .layout import Cell, Maze
from .physics import BallMazeWorld

HOLE_CHAR = "O"
HOLE_RADIUS_FRAC = 0.4  # capture-disc radius / cell
HOLE_RGBA = (0.28, 0.08, 0.35, 1.0)  # dark purple: none of the board's other colours (robomaze.maze.draw)
HOLE_DRAW_Z = 0.0004  # m above the floor: over the goal pad's 0.0002, under the ball
REACH_SPEED_GAIN = 0.5  # m/s: the most the ball's speed can rise within one control step (see advance)
_WINDOW = (1, 3)  # segments searched behind / ahead of the last projection


# ------------------------------------------------------------------ layouts
def parse_labyrinth(text: str, *, source: str | None = None) -> tuple[Maze, tuple[Cell, ...]]:
    """Parse a layout with ``O`` for a hole (otherwise `Maze.from_text`'s characters)."""
    holes = [(r, c) for r, line in enumerate(_body(text)) for c, ch in enumerate(line) if ch == HOLE_CHAR]
    maze = Maze.from_text(text.replace(HOLE_CHAR, "."), source=source)
    return maze, check_holes(maze, holes)


def _body(text: str) -> list[str]:
    lines = text.splitlines()
    while lines and lines[0].strip() == "":
        lines.pop(0)
    return lines


def labyrinth_text(maze: Maze, holes: Iterable[Cell]) -> str:
    """`Maze.to_text` with ``O`` on every hole (round-trips through `parse_labyrinth`)."""
    rows = [list(line) for line in maze.to_text().splitlines()]
    for r, c in holes:
        rows[r][c] = HOLE_CHAR
    return "\n".join("".join(r) for r in rows) + "\n"


def check_holes(maze: Maze, holes: Iterable[Sequence[int]]) -> tuple[Cell, ...]:
    """Validate hole cells: inside the grid, free, not start or goal, distinct, a path left."""
    out: list[Cell] = []
    h, w = maze.shape
    for hole in holes:
        cell = tuple(int(v) for v in hole)
        if len(cell) != 2:
            raise ValueError(f"a hole must be a (row, col) pair, got {hole!r}")
        r, c = cell
        if not (0 <= r < h and 0 <= c < w):
            raise ValueError(f"hole {cell} lies outside the {h}x{w} maze")
        if maze.walls[r, c]:
            raise ValueError(f"hole {cell} lies on a wall")
        if cell == maze.start:
            raise ValueError(f"hole {cell} lies on the start cell")
        if cell == maze.goal:
            raise ValueError(f"hole {cell} lies on the goal cell")
        if cell in out:
            raise ValueError(f"hole {cell} is given twice")
        out.append(cell)
    if labyrinth_path(maze, out) is None:
        raise ValueError(f"the holes {out} leave no path from start {maze.start} to goal {maze.goal}")
    return tuple(out)


def labyrinth_path(maze: Maze, holes: Iterable[Cell] = ()) -> list[Cell] | None:
    """A shortest 4-connected path of cells from start to goal that avoids the holes, or None."""
    blocked = maze.walls.copy()
    for r, c in holes:
        blocked[r, c] = True
    if blocked[maze.start] or blocked[maze.goal]:
        return None
    return Maze(blocked, maze.start, maze.goal).shortest_path()


def place_holes(maze: Maze, k: int, rng: np.random.Generator) -> tuple[Cell, ...]:
    """``k`` holes drawn from ``rng`` among the free cells off the shortest path.

    Cells beside the path (a 4-neighbour of a path cell: the wrong turns and
    overshoots of CyberRunner's board) are drawn first, the other off-path
    free cells only when those run out. Neither the start nor the goal is
    ever a hole, and the path is left intact, so the maze stays solvable.
    """
    if int(k) != k or k < 0:
        raise ValueError(f"holes must be an integer >= 0, got {k!r}")
    path = maze.shortest_path()
    if path is None:
        raise ValueError("the maze has no path from start to goal: holes go beside a path")
    on_path = set(path)
    h, w = maze.shape
    off = [(r, c) for r in range(h) for c in range(w) if not maze.walls[r, c] and (r, c) not in on_path]
    if k > len(off):
        raise ValueError(f"holes={k} but the maze has only {len(off)} free cells off the shortest path")
    beside = [cell for cell in off if any((cell[0] + dr, cell[1] + dc) in on_path
                                         for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)))]
    rest = [cell for cell in off if cell not in set(beside)]
    chosen: list[Cell] = []
    for pool in (beside, rest):
        need = k - len(chosen)
        if need <= 0:
            break
        take = min(need, len(pool))
        idx = rng.choice(len(pool), size=take, replace=False)
        chosen.extend(pool[i] for i in sorted(int(i) for i in idx))
    return tuple(chosen)


ROUTES = ("longest", "generator")


def longest_route(walls, name: str = "") -> Maze:
    """The maze of ``walls`` with start and goal at the two ends of its longest shortest path (its diameter).

    The BRIO board's path runs across the whole board; the generator's start and
    goal (placed by tilt-MDP difficulty) are often a few cells apart. Exact: all
    pairs of free cells by breadth-first search (SciPy). Ties go to the first
    pair in row-major order, the start to the first cell of that pair.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import shortest_path

    walls = np.asarray(walls, dtype=bool)
    shape = walls.shape
    free = ~walls
    idx = -np.ones(shape, dtype=np.int64)
    cells = np.argwhere(free)
    idx[free] = np.arange(len(cells))
    rows, cols = [], []
    for dr, dc in ((0, 1), (1, 0)):
        a = free[: shape[0] - dr, : shape[1] - dc] & free[dr:, dc:]
        r, c = np.nonzero(a)
        rows.append(idx[r, c])
        cols.append(idx[r + dr, c + dc])
    i, j = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(len(cells), len(cells))).tocsr()
    dist = shortest_path(graph, directed=False, unweighted=True)
    dist[~np.isfinite(dist)] = -1
    a, b = np.unravel_index(int(np.argmax(dist)), dist.shape)
    if dist[a, b] < 1:
        raise ValueError("the maze has no two connected free cells: no route to place")
    start, goal = (tuple(int(v) for v in cells[k]) for k in (a, b))
    return Maze(walls, start, goal, name=name)


# --------------------------------------------------------------------- path
def waypoints(path: Sequence[Cell], geo: BoardGeometry) -> np.ndarray:
    """Board-frame waypoints (n, 2) of a cell path, corners cut to the ball's radius (module docstring)."""
    pts = np.array([geo.cell_center(c) for c in path], dtype=float)
    slack = geo.cell / 2.0 - geo.ball_radius
    out = pts.copy()
    for i in range(1, len(pts) - 1):
        d_in = pts[i] - pts[i - 1]
        d_out = pts[i + 1] - pts[i]
        d_in /= np.linalg.norm(d_in)
        d_out /= np.linalg.norm(d_out)
        if abs(float(d_in @ d_out)) < 0.5:  # a turn
            out[i] = pts[i] + (d_out - d_in) * slack
    return out


class PathTracker:
    """Arc length of the ball's projection on a waypoint polyline, tracked from the start."""

    def __init__(self, points: np.ndarray):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError(f"a path needs at least 2 waypoints of shape (n, 2), got {pts.shape}")
        self.points = pts
        seg = np.diff(pts, axis=0)
        self._seg = seg
        self._len = np.linalg.norm(seg, axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(self._len)])
        self.length = float(self._cum[-1])
        self._pts_l, self._seg_l, self._len2_l = pts.tolist(), seg.tolist(), (self._len ** 2).tolist()
        self.reset()

    def reset(self) -> None:
        self.segment = 0
        self.s = 0.0
        self.deviation = 0.0

    def update(self, xy) -> float:
        """Project ``xy`` (board frame) near the last segment; returns the arc length ``s`` (m)."""
        x, y = float(xy[0]), float(xy[1])
        lo = max(0, self.segment - _WINDOW[0])
        hi = min(len(self._seg), self.segment + _WINDOW[1] + 1)
        best = None
        pts, seg, seg_l2 = self._pts_l, self._seg_l, self._len2_l  # plain floats: this runs every step
        for i in range(lo, hi):
            (px, py), (sx, sy) = pts[i], seg[i]
            t = min(1.0, max(0.0, ((x - px) * sx + (y - py) * sy) / seg_l2[i]))
            d = math.hypot(px + t * sx - x, py + t * sy - y)
            if best is None or d < best[0] - 1e-12:
                best = (d, i, t)
        d, i, t = best
        self.segment, self.deviation = i, d
        self.s = float(self._cum[i] + t * self._len[i])
        return self.s

    def snap_to_goal(self) -> None:
        self.segment, self.s, self.deviation = len(self._seg) - 1, self.length, 0.0

    def ahead(self, n: int) -> np.ndarray:
        """The next ``n`` waypoints after the current segment's start, padded with the goal."""
        idx = np.minimum(np.arange(self.segment + 1, self.segment + 1 + n), len(self.points) - 1)
        return self.points[idx].copy()


# -------------------------------------------------------------------- holes
def segment_meets_disc(x0: float, y0: float, x1: float, y1: float, cx: float, cy: float, radius: float) -> bool:
    """Does the segment (x0, y0)-(x1, y1) come strictly within ``radius`` of (cx, cy)?"""
    dx, dy = x1 - x0, y1 - y0
    den = dx * dx + dy * dy
    t = 0.0 if den == 0.0 else min(1.0, max(0.0, ((cx - x0) * dx + (cy - y0) * dy) / den))
    return math.hypot(x0 + t * dx - cx, y0 + t * dy - cy) < radius


class LabyrinthWorld(BallMazeWorld):
    """`BallMazeWorld` with holes: `advance` steps one physics step at a time and stops
    when the ball falls (``fell``; the ball is then held where it fell) or is captured."""

    def __init__(self, maze: Maze, **kwargs):
        self.hole_cells: tuple[Cell, ...] = ()
        self._holes = np.zeros((0, 2))
        super().__init__(maze, **kwargs)
        self.hole_radius = HOLE_RADIUS_FRAC * self.geo.cell
        self._dt = float(self.model.opt.timestep)

    def apply_variation(self, servo_bias=(0.0, 0.0), rolling: float = 0.0, restitution: float | None = None) -> None:
        """One episode's deviations from the nominal board (model parameters: the step's cost is unchanged).

        ``servo_bias`` (rad, tilt_x and tilt_y): a constant error of each servo's zero, so the board
        holds target + bias. ``rolling``: a Coulomb rolling resistance ``rolling m g`` on each board
        axis of the ball (frictionloss on its slides), on top of the board's viscous drag. ``restitution``:
        the walls' (None: the board's own, `WALL_RESTITUTION`).
        """
        from .board import BALL_SOLREF, WALL_RESTITUTION, damping_ratio_for_restitution

        m = self.model
        if not hasattr(self, "_nominal"):
            self._nominal = (m.actuator_biasprm.copy(), m.dof_frictionloss.copy(), m.pair_solref.copy())
        bias0, fric0, solref0 = self._nominal
        m.actuator_biasprm[:] = bias0
        m.dof_frictionloss[:] = fric0
        m.pair_solref[:] = solref0
        kp = m.actuator_gainprm[self._act, 0]
        m.actuator_biasprm[self._act, 0] = kp * np.asarray(servo_bias, dtype=float)  # kp (ctrl + bias - q)
        if rolling < 0:
            raise ValueError(f"rolling must be >= 0, got {rolling}")
        g = float(np.linalg.norm(m.opt.gravity))
        mass = float(m.body("ball").mass[0])
        for adr in self._vb[:2]:
            m.dof_frictionloss[adr] = rolling * mass * g
        e = WALL_RESTITUTION if restitution is None else float(restitution)
        # A pair's solref is the mean of the ball's and the wall's (robomaze.maze.board.pair_contact_params).
        ratio = (BALL_SOLREF[1] + damping_ratio_for_restitution(e)) / 2.0
        walls = [i for i in range(m.npair) if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(m.pair_geom2[i]))
                 .startswith(("wall", "rim"))]
        m.pair_solref[walls, 1] = ratio

    def set_holes(self, holes: Iterable[Cell]) -> None:
        self.hole_cells = tuple(holes)
        self._holes = np.array([self.geo.cell_center(c) for c in self.hole_cells]).reshape(-1, 2)

    def reset(self, ball_xy=None) -> None:
        super().reset(ball_xy)
        self.fell = False
        self.fell_into: Cell | None = None

    def _decorate_scene(self, scene) -> None:
        # Render-only discs in the board's current pose (xmat: the board frame's axes in the world).
        if not len(self._holes):
            return
        rot = self.data.xmat[self._board].reshape(3, 3)
        centres = self.board_to_world(np.column_stack([self._holes, np.full(len(self._holes), HOLE_DRAW_Z)]))
        size = np.array([self.hole_radius, HOLE_DRAW_Z / 2, 0.0])
        rgba = np.array(HOLE_RGBA, dtype=np.float32)
        mat = rot.ravel()
        for pos in centres:
            if scene.ngeom >= scene.maxgeom:
                raise RuntimeError(f"the render scene holds at most {scene.maxgeom} geoms: no room for the holes")
            mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_CYLINDER, size, pos, mat, rgba)
            scene.ngeom += 1

    def hole_hit(self, x0: float, y0: float, x1: float, y1: float) -> int:
        """Index of the first hole whose capture disc the segment meets, or -1."""
        r = self.hole_radius
        for i, (cx, cy) in enumerate(self._holes.tolist()):
            if segment_meets_disc(x0, y0, x1, y1, cx, cy, r):
                return i
        return -1

    def advance(self, n: int) -> tuple[bool, Cell, Cell]:
        if self.fell:
            raise RuntimeError("the ball fell through a hole: reset the world")
        q, a = self._q, self._sqb.start
        x0, y0 = q[a:a + 2].tolist()
        if len(self.hole_cells) and self._holes_out_of_reach(x0, y0, int(n)):
            # No hole within reach of this call: one mj_step call for all n steps (the per-step segment
            # test below would find nothing). The straight segment of the whole call is still tested.
            captured, before, after = BallMazeWorld.advance(self, n)
            if not captured:
                x1, y1 = q[a:a + 2].tolist()
                i = self.hole_hit(x0, y0, x1, y1)
                if i >= 0:
                    self._fall(i)
                    after = self.fell_into
            return captured, before, after
        captured, before, after = False, None, None
        for _ in range(int(n)):
            x0, y0 = q[a:a + 2].tolist()
            captured, b, after = BallMazeWorld.advance(self, 1)
            before = b if before is None else before
            if captured:
                break
            x1, y1 = q[a:a + 2].tolist()
            i = self.hole_hit(x0, y0, x1, y1)
            if i >= 0:
                self._fall(i)
                after = self.fell_into
                break
        return captured, before, after

    def _fall(self, i: int) -> None:
        self.fell, self.fell_into = True, self.hole_cells[i]
        self.set_ball(self._holes[i])  # the ball drops into the hole and stays there

    def _holes_out_of_reach(self, x: float, y: float, n: int) -> bool:
        """True when no capture disc can be reached within ``n`` physics steps from (x, y).

        Reach bound: (current speed + ``REACH_SPEED_GAIN``) x the call's duration. Gaining
        REACH_SPEED_GAIN (0.5 m/s) within one 0.05 s control step would take 10 m/s^2, eight times
        what the steepest tilt gives (5/7 g sin 10 deg = 1.2 m/s^2); walls only take speed away.
        """
        vx, vy = self._v[self._svb].tolist()
        reach = (math.hypot(vx, vy) + REACH_SPEED_GAIN) * n * self._dt + self.hole_radius
        d2 = ((self._holes[:, 0] - x) ** 2 + (self._holes[:, 1] - y) ** 2).min()
        return bool(d2 > reach * reach)


def free_off_path(maze: Maze) -> int:
    """How many free cells lie off the shortest path (the most holes `place_holes` can place)."""
    path = maze.shortest_path()
    return 0 if path is None else int((~maze.walls).sum()) - len(path)


__all__ = ["HOLE_CHAR", "HOLE_RADIUS_FRAC", "LabyrinthWorld", "PathTracker", "ROUTES", "longest_route",
           "check_holes", "free_off_path", "labyrinth_path", "labyrinth_text", "parse_labyrinth", "place_holes",
           "segment_meets_disc", "waypoints"]
