"""The physical labyrinth board as a reusable `mujoco.MjSpec` part.

`board_spec(maze)` returns a spec whose world body holds one body, ``board``: a
flat board in the path colour, the maze's walls merged into few boxes, a rim
that keeps the ball on the board, four red corner markers on the rim, start and
goal pads, a goal pocket and a handle. The pocket catches the ball the moment
its centre is over the goal cell (the tilt MDP's rule): `hold_in_pocket`
narrows the ball's slide limits to that cell, so it stays there at any tilt. The ball is a child body of the board. MuJoCo 4 only allows free joints
on top-level bodies, so the ball moves on three slide joints along the board's
axes (its coordinates are the board-frame position) and the part stays
attachable to any mount or hand (``parent_site.attach_body(spec.body("board"),
prefix)`` or ``parent.attach(spec, site=..., prefix=...)``). Rolling is the
effective-mass model: the in-plane slides carry an armature of 2/5 of the ball's
mass, so a ball on a tilted board accelerates at 5/7 g sin(tilt) exactly as a
solid ball rolling without slipping, with frictionless contacts and no spin
degrees of freedom (the red ball looks the same at any spin). It is 1.5x
cheaper per step than a spinning ball with frictional contacts
(``ROLLING_MODEL = "spin"``, kept for comparison).

Board frame: origin at the centre of the floor's top surface (or at the handle's
grip point with ``origin="handle"``), x towards the maze's east (column + 1), y
towards its north (row - 1), z up. Cell ``(r, c)`` has its centre at
``x = (c + 0.5 - W / 2) * cell``, ``y = (H / 2 - r - 0.5) * cell``.

Physical sizes (defaults): board 0.30 m across including a 0.02 m rim, so a
32 x 32 maze has 8.1 mm cells; ball radius 0.35 cells (below half a cell, so it
fits every corridor), steel (7800 kg/m^3); walls 2.4 ball radii high; the ball's
vertical slide is limited to the wall height (an invisible lid), so a bouncing
ball cannot hop a wall. Ball physics follows the BRIO-like model of Lassahn &
Hensel (REFERENCES.md):

* rolling resistance 0.00118: MuJoCo's dry joint friction (``frictionloss``) on
  the two in-plane slides, ``ROLLING_RESISTANCE * m * g`` (the normal force of a
  board tilted by at most 10 degrees is within 1.5 % of ``m g``; per axis, so a
  diagonal roll meets up to sqrt(2) of it, negligible at this size). A ball on a
  level board decelerates at 5/7 * 0.00118 * g = 8 mm/s^2: it coasts across the
  board, as a steel ball on a BRIO board does. No viscous drag (``BALL_DRAG``
  = 0; until this version it was 1.5 / s, which stopped a ball mid-corridor
  within a second and had no counterpart on a real board);
* wall restitution about 0.11: the walls' contact (time constant 4 ms, damping
  ratio 0.575 on the geom; MuJoCo mixes it with the ball's default, 0.012 s and
  0.79, and raises the time constant to two steps, as `pair_contact_params`
  spells out) bounces a ball that hits a wall head on at 0.2 m/s on the 16 x 16
  board back at 0.1 of its speed (measured, tests/test_board.py). A soft contact
  sampled at 6.25 ms over a few steps is not a constant-restitution law: measured
  head-on, 0.10 / 0.12 / 0.38 at 0.05 / 0.2 / 0.5 m/s on the 16 x 16 board and
  0.14 / 0.35 / 0.05 on the 32 x 32 one (2.8 mm ball). The same softness lets a
  ball at the board's top speeds (0.5-0.6 m/s, reached without viscous drag)
  sink up to about 1.3 radii into a wall face for a step or two, its centre
  then just inside the wall cell; it never passes a wall, and at rest it lies
  outside every wall cell (tests/test_board.py). A stiffer wall needs a shorter
  time step (``timestep``): at 3.125 ms it sinks at most 0.7 radii, at half the speed;
* their edge friction (0.00212) is small enough to leave out.

Collision bits: board geoms have contype 0 / conaffinity 2 and the ball contype
2 / conaffinity 0, so the ball collides with the board and nothing else in a
scene collides with either (an iCub hand holding the board does not fight it).
Given the spec it builds in (``build_board(parent, geo, spec=spec)``, as the tilt
mount does), the ball's contacts are instead explicit contact pairs (ball-floor,
ball-wall, ball-rim) and every board geom has contype = conaffinity = 0: MuJoCo's
broadphase then has nothing to sweep, where with collision bits it bounds all
~100 board geoms of a 32 x 32 board every step (the pairs make that board's
step 1.4x faster, measured with perf and ``scripts/bench_ballmaze.py``). The pairs carry the very contact
parameters MuJoCo mixes from the two geoms in the collision-bit model
(`pair_contact_params`), so both give the same trajectories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .draw import BALL_RGB, GOAL_RGB, MARKER_RGB, PATH_RGB, START_RGB, WALL_RGB
from .layout import Cell, Maze

BOX = mujoco.mjtGeom.mjGEOM_BOX
SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE
CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER

HANDLE_RGB = (120, 120, 128)
BALL_DENSITY = 7800.0  # steel
BOARD_DENSITY = 700.0  # wood
WALL_RESTITUTION = 0.11
ROLLING_RESISTANCE = 0.00118
SLIDING_FRICTION = 0.3
GRAVITY = 9.81  # m/s^2, MuJoCo's default gravity, which every scene here keeps
BALL_DRAG = 0.0  # 1/s: viscous drag on the slides, off (a knob kept for comparison with earlier versions)
ROLLING_MODEL = "effective_mass"  # or "spin": a ball joint and frictional contacts
# Contact parameters of the ball geom: MuJoCo's defaults, written out because
# the explicit contact pairs repeat what MuJoCo mixes from the ball's and the
# board geom's values (`pair_contact_params`).
BALL_SOLREF = (0.02, 1.0)
BALL_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
FLOOR_SOLREF = (0.01, 1.0)
FLOOR_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
WALL_SOLIMP = BALL_SOLIMP
MARKER_NAMES = ("marker_nw", "marker_ne", "marker_se", "marker_sw")
# geom/site group 3 is hidden by MuJoCo's default visual options.
HIDDEN_GROUP = 3
MARKER_THICKNESS = 0.001


def rgba(rgb, alpha: float = 1.0) -> list[float]:
    return [rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, alpha]


def damping_ratio_for_restitution(e: float) -> float:
    """Damping ratio of a linear spring-damper contact whose restitution is ``e``."""
    if not 0.0 < e < 1.0:
        raise ValueError(f"restitution must lie in (0, 1), got {e}")
    k = -math.log(e) / math.pi
    return k / math.sqrt(1.0 + k * k)


def merge_rectangles(walls: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of ``walls`` with few disjoint rectangles.

    Returns ``(r0, c0, r1, c1)`` inclusive. Greedy: grow a run along one axis,
    then extend it along the other while the whole run stays wall; both axis
    orders are tried and the smaller cover is kept. Exact cover, no overlap.
    """
    walls = np.asarray(walls, dtype=bool)

    def cover(grid: np.ndarray) -> list[tuple[int, int, int, int]]:
        h, w = grid.shape
        used = np.zeros_like(grid)
        out = []
        for r in range(h):
            c = 0
            while c < w:
                if not grid[r, c] or used[r, c]:
                    c += 1
                    continue
                c2 = c
                while c2 + 1 < w and grid[r, c2 + 1] and not used[r, c2 + 1]:
                    c2 += 1
                r2 = r
                while r2 + 1 < h and grid[r2 + 1, c:c2 + 1].all() and not used[r2 + 1, c:c2 + 1].any():
                    r2 += 1
                used[r:r2 + 1, c:c2 + 1] = True
                out.append((r, c, r2, c2))
                c = c2 + 1
        return out

    rows_first = cover(walls)
    cols_first = [(c0, r0, c1, r1) for (r0, c0, r1, c1) in cover(walls.T)]
    return rows_first if len(rows_first) <= len(cols_first) else cols_first


@dataclass(frozen=True)
class BoardGeometry:
    """Sizes of a built board and conversions between cells and board-frame metres."""

    maze: Maze
    cell: float
    rim: float
    ball_radius: float
    wall_height: float
    floor_thickness: float
    marker_radius: float
    origin: tuple[float, float, float]  # board-frame position of the spec body's frame origin

    @property
    def shape(self) -> tuple[int, int]:
        return self.maze.shape

    @property
    def half_extent(self) -> tuple[float, float]:
        """Half width (x) and half height (y) of the maze area, metres."""
        h, w = self.maze.shape
        return w * self.cell / 2.0, h * self.cell / 2.0

    @property
    def board_extent(self) -> tuple[float, float]:
        """Full width and height of the board including the rim, metres."""
        hx, hy = self.half_extent
        return 2 * (hx + self.rim), 2 * (hy + self.rim)

    def cell_center(self, cell: Cell) -> np.ndarray:
        h, w = self.maze.shape
        r, c = cell
        return np.array([(c + 0.5 - w / 2.0) * self.cell, (h / 2.0 - r - 0.5) * self.cell])

    def cell_of(self, xy) -> Cell:
        """The (row, col) containing board-frame point ``xy``; may lie outside the grid."""
        h, w = self.maze.shape
        x, y = float(xy[0]), float(xy[1])
        return int(math.floor(h / 2.0 - y / self.cell)), int(math.floor(x / self.cell + w / 2.0))

    def inside_grid(self, xy) -> bool:
        hx, hy = self.half_extent
        return abs(float(xy[0])) < hx and abs(float(xy[1])) < hy

    def marker_positions(self) -> np.ndarray:
        """Board-frame centres of the four markers' top faces (NW, NE, SE, SW), shape (4, 3)."""
        hx, hy = self.half_extent
        ox, oy = hx + self.rim / 2.0, hy + self.rim / 2.0
        z = self.wall_height + MARKER_THICKNESS
        return np.array([[-ox, oy, z], [ox, oy, z], [ox, -oy, z], [-ox, -oy, z]])

    def grid_corners(self) -> np.ndarray:
        """Board-frame corners of the maze area on the floor plane (NW, NE, SE, SW), shape (4, 3)."""
        hx, hy = self.half_extent
        return np.array([[-hx, hy, 0.0], [hx, hy, 0.0], [hx, -hy, 0.0], [-hx, -hy, 0.0]])

    def handle_grip(self) -> np.ndarray:
        """Board-frame point where a hand grips the handle (south of the board)."""
        _, hy = self.half_extent
        return np.array([0.0, -(hy + self.rim + 0.05), -self.floor_thickness / 2.0])


def board_geometry(maze: Maze, *, board_size: float = 0.30, rim: float = 0.02, ball_frac: float = 0.35,
                   origin: str = "center") -> BoardGeometry:
    if not 0.05 <= board_size <= 2.0:
        raise ValueError(f"board_size must lie in [0.05, 2.0] m, got {board_size}")
    if not 0.0 < rim < board_size / 4:
        raise ValueError(f"rim must lie in (0, board_size / 4), got {rim}")
    if not 0.1 <= ball_frac < 0.5:
        raise ValueError(f"ball_frac (ball radius / cell) must lie in [0.1, 0.5), got {ball_frac}")
    if origin not in ("center", "handle"):
        raise ValueError(f"origin must be 'center' or 'handle', got {origin!r}")
    cell = (board_size - 2 * rim) / max(maze.shape)
    r = ball_frac * cell
    geo = BoardGeometry(maze=maze, cell=cell, rim=rim, ball_radius=r, wall_height=2.4 * r,
                        floor_thickness=max(0.004, 1.2 * r),
                        marker_radius=0.4 * rim, origin=(0.0, 0.0, 0.0))
    if origin == "handle":
        g = geo.handle_grip()
        geo = BoardGeometry(**{**geo.__dict__, "origin": (float(g[0]), float(g[1]), float(g[2]))})
    return geo


def board_spec(maze: Maze, **kwargs) -> tuple[mujoco.MjSpec, BoardGeometry]:
    """A spec holding the board body (with its ball) for ``maze``; see the module docstring.

    Keyword arguments go to `board_geometry` (``board_size``, ``rim``, ``ball_frac``,
    ``origin``). Body names: ``board``, ``ball``; joints ``ball_x``, ``ball_y``,
    ``ball_z``, ``ball_rot``; sites ``marker_nw`` ... ``marker_sw``, ``handle_grip``,
    ``board_center``; the ball geom ``ball``.
    """
    geo = board_geometry(maze, **kwargs)
    spec = mujoco.MjSpec()
    spec.modelname = "ball_maze_board"
    build_board(spec.worldbody, geo)
    return spec, geo


def wall_solref() -> tuple[float, float]:
    """The wall and rim geoms' solref: a 4 ms time constant at the damping ratio of `WALL_RESTITUTION`."""
    return 0.004, damping_ratio_for_restitution(WALL_RESTITUTION)


def pair_contact_params(solref, solimp) -> dict:
    """Contact-pair attributes equal to what MuJoCo uses for a ball-geom contact
    under collision bits, for a board geom with ``solref`` and ``solimp``.

    MuJoCo mixes two geoms' solref and solimp by their solmix weights (both 1
    here: the mean), takes the larger condim and the element-wise larger
    friction (the ball's and the board's are equal).
    """
    condim = 3 if ROLLING_MODEL == "spin" else 1
    return dict(condim=condim,
                solref=[(a + b) / 2.0 for a, b in zip(BALL_SOLREF, solref)],
                solimp=[(a + b) / 2.0 for a, b in zip(BALL_SOLIMP, solimp)])


def build_board(parent, geo: BoardGeometry, *, spec: mujoco.MjSpec | None = None):
    """Add the ``board`` body (and its ball) under ``parent`` (an MjsBody); returns the board body.

    ``spec``: the spec that holds ``parent``. Given, the ball's contacts are
    explicit contact pairs and the board has no collision bits (see the module
    docstring: the same contacts, a cheaper broadphase); the part is then bound to
    this spec's names, so attach it elsewhere through `board_spec` instead.
    """
    maze = geo.maze
    h, w = maze.shape
    o = -np.asarray(geo.origin)
    cell, rim, r = geo.cell, geo.rim, geo.ball_radius
    hx, hy = geo.half_extent
    ft, wh = geo.floor_thickness, geo.wall_height
    # Frictionless contacts with the effective-mass ball (its rolling is in the
    # slides' inertia); frictional ones with a spinning ball.
    bits = dict(contype=0, conaffinity=2) if spec is None else dict(contype=0, conaffinity=0)
    solid = dict(bits, condim=3 if ROLLING_MODEL == "spin" else 1,
                 friction=[SLIDING_FRICTION, 0.005, ROLLING_RESISTANCE * r])
    wall_ref = list(wall_solref())
    board = parent.add_body(name="board", pos=list(o * 0))  # frame at the parent's site/frame
    board.add_site(name="board_center", pos=list(o), size=[0.002, 0, 0], group=HIDDEN_GROUP)

    def box(name, centre, half, colour, **extra):
        kw = dict(solid)
        kw.update(extra)
        return board.add_geom(name=name, type=BOX, size=list(half), pos=list(np.asarray(centre) + o),
                              rgba=rgba(colour), density=BOARD_DENSITY, **kw)

    # Floor: one seamless box. Coplanar floor pieces around a hole would give the
    # soft contact an edge at every seam, and a ball slowed to a crawl stalls there.
    ex, ey = hx + rim, hy + rim
    gx, gy = geo.cell_center(maze.goal)
    c2 = cell / 2.0
    zc = -ft / 2.0
    # Stiffer than MuJoCo's default contact (time constant 0.02 s): a ball on a
    # board whipped between tilt extremes sinks under a third of its radius.
    box("floor", (0.0, 0.0, zc), (ex, ey, ft / 2), PATH_RGB, solref=list(FLOOR_SOLREF), solimp=list(FLOOR_SOLIMP))
    # Goal pocket: a dark pad; the catch that holds a captured ball is the slides'
    # joint limits, narrowed to the goal cell by `hold_in_pocket`.
    board.add_geom(name="goal_pocket", type=BOX, size=[c2, c2, 0.0002], pos=[gx + o[0], gy + o[1], 0.0002 + o[2]],
                   rgba=rgba(GOAL_RGB), contype=0, conaffinity=0, mass=0)
    # Start pad: visual only, a hair above the floor (no bump for the ball).
    sx, sy = geo.cell_center(maze.start)
    board.add_geom(name="start_pad", type=BOX, size=[c2 * 0.9, c2 * 0.9, 0.0002], pos=[sx + o[0], sy + o[1], 0.0002 + o[2]],
                   rgba=rgba(START_RGB), contype=0, conaffinity=0, mass=0)
    # Walls: merged rectangles of the wall grid, plus the rim.
    for i, (r0, k0, r1, k1) in enumerate(merge_rectangles(maze.walls)):
        x0, x1 = (k0 - w / 2.0) * cell, (k1 + 1 - w / 2.0) * cell
        y1, y0 = (h / 2.0 - r0) * cell, (h / 2.0 - r1 - 1) * cell
        box(f"wall{i}", ((x0 + x1) / 2, (y0 + y1) / 2, wh / 2), ((x1 - x0) / 2, (y1 - y0) / 2, wh / 2), WALL_RGB,
            solref=wall_ref, solimp=list(WALL_SOLIMP))
    rims = [((0, hy + rim / 2), (ex, rim / 2)), ((0, -hy - rim / 2), (ex, rim / 2)),
            ((hx + rim / 2, 0), (rim / 2, hy)), ((-hx - rim / 2, 0), (rim / 2, hy))]
    for i, ((x, y), (ax, ay)) in enumerate(rims):
        box(f"rim{i}", (x, y, wh / 2), (ax, ay, wh / 2), WALL_RGB, solref=wall_ref, solimp=list(WALL_SOLIMP))
    # Corner markers: flat red discs on the rim's corners, visual only.
    for name, p in zip(MARKER_NAMES, geo.marker_positions()):
        board.add_geom(name=name, type=CYLINDER, size=[geo.marker_radius, MARKER_THICKNESS / 2, 0],
                       pos=list(p + o - [0, 0, MARKER_THICKNESS / 2]), rgba=rgba(MARKER_RGB), contype=0,
                       conaffinity=0, mass=0)
        board.add_site(name=name, pos=list(p + o), size=[0.001, 0, 0], group=HIDDEN_GROUP)
    # Handle: a grey bar south of the rim, what a hand grips.
    grip = geo.handle_grip()
    board.add_geom(name="handle_arm", type=BOX, size=[0.012, 0.025 + 0.001, ft / 2],
                   pos=[o[0], -(ey + 0.025) + o[1], zc + o[2]], rgba=rgba(HANDLE_RGB), contype=0, conaffinity=0,
                   density=BOARD_DENSITY)
    board.add_geom(name="handle", type=CYLINDER, size=[0.008, 0.04, 0], pos=list(grip + o),
                   quat=[math.sqrt(0.5), 0, math.sqrt(0.5), 0], rgba=rgba(HANDLE_RGB), contype=0, conaffinity=0,
                   density=BOARD_DENSITY)
    board.add_site(name="handle_grip", pos=list(grip + o), size=[0.003, 0, 0], group=HIDDEN_GROUP)
    # Ball: three slides along the board axes and a ball joint (see module docstring).
    # Joint refs equal the body's start offsets, so the slides' qpos is the ball's
    # board-frame position (MuJoCo displaces a slide by qpos - qpos0 = qpos - ref).
    # MuJoCo drops contacts between a body and its parent (filterparent), so the
    # x slide sits in a carriage body of negligible mass (1e-7 kg against the
    # ball's 1e-4 kg or more) and the ball is the carriage's child.
    bx, by = geo.cell_center(maze.start)
    carriage = board.add_body(name="ball_carriage", pos=[bx + o[0], by + o[1], r + o[2]], mass=1e-7,
                              inertia=[1e-12, 1e-12, 1e-12])
    # Rolling resistance: dry friction on the in-plane slides, Crr * m * g (module
    # docstring); viscous drag only if BALL_DRAG is set.
    drag = BALL_DRAG * BALL_DENSITY * 4.0 / 3.0 * math.pi * r ** 3
    rolling_loss = ROLLING_RESISTANCE * BALL_DENSITY * 4.0 / 3.0 * math.pi * r ** 3 * GRAVITY
    # Effective-mass rolling: armature 2/5 m on the in-plane slides makes the
    # translational inertia 7/5 m, so under gravity m g the ball accelerates at
    # 5/7 g sin(tilt), exactly a solid ball rolling without slipping.
    mass = BALL_DENSITY * 4.0 / 3.0 * math.pi * r ** 3
    arm = 0.4 * mass if ROLLING_MODEL == "effective_mass" else 0.0
    # The in-plane slides are limited to the maze area (never reached: the rim
    # stops the ball first); `hold_in_pocket` narrows them to the goal cell.
    lim = dict(limited=mujoco.mjtLimited.mjLIMITED_TRUE)
    carriage.add_joint(name="ball_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0], ref=float(bx), damping=drag,
                       frictionloss=rolling_loss, armature=arm, range=[-hx, hx], **lim)
    ball = carriage.add_body(name="ball")
    ball.add_joint(name="ball_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0], ref=float(by), damping=drag,
                   frictionloss=rolling_loss, armature=arm, range=[-hy, hy], **lim)
    # The z slide's upper limit is the lid: a bouncing ball stays below the wall
    # tops (a joint limit costs nothing until reached; a lid geom would be a
    # collision candidate at every step).
    ball.add_joint(name="ball_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], ref=float(r),
                   limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, wh - r], solref_limit=[0.01, 1.0])
    if ROLLING_MODEL == "spin":
        ball.add_joint(name="ball_rot", type=mujoco.mjtJoint.mjJNT_BALL)
    ball.add_geom(name="ball", type=SPHERE, size=[r, 0, 0], rgba=rgba(BALL_RGB), density=BALL_DENSITY,
                  contype=2 if spec is None else 0, conaffinity=0, condim=3 if ROLLING_MODEL == "spin" else 1,
                  friction=[SLIDING_FRICTION, 0.005, ROLLING_RESISTANCE * r], solref=list(BALL_SOLREF),
                  solimp=list(BALL_SOLIMP))
    if spec is not None:
        friction = [SLIDING_FRICTION, SLIDING_FRICTION, 0.005, ROLLING_RESISTANCE * r, ROLLING_RESISTANCE * r]
        solids = [g.name for g in board.geoms if g.name == "floor" or g.name.startswith(("wall", "rim"))]
        for name in solids:
            ref, imp = (FLOOR_SOLREF, FLOOR_SOLIMP) if name == "floor" else (wall_ref, WALL_SOLIMP)
            spec.add_pair(geomname1="ball", geomname2=name, friction=friction, **pair_contact_params(ref, imp))
    return board


def hold_in_pocket(model: mujoco.MjModel, geo: BoardGeometry, *, hold: bool = True, prefix: str = "") -> None:
    """Close (``hold=True``) or open the goal pocket's catch on a compiled model.

    The catch is the ball's x/y slide limits: closed, they keep its centre within
    the goal cell (it touches no wall there); open, they span the maze area.
    ``prefix`` is the one the board was attached with.
    """
    hx, hy = geo.half_extent
    gx, gy = geo.cell_center(geo.maze.goal)
    room = max(1e-4, geo.cell / 2.0 - geo.ball_radius)
    for axis, centre, half in (("x", gx, hx), ("y", gy, hy)):
        j = model.joint(f"{prefix}ball_{axis}").id
        model.jnt_range[j] = (centre - room, centre + room) if hold else (-half, half)
