"""The ball-maze board in MuJoCo: a two-axis tilt mount, cameras, the macro tilt.

`scene_spec(maze)` puts the board part of `robomaze.maze.board` on a mount with
two hinges (``tilt_x`` about the world x axis, outer; ``tilt_y`` about the
board's y axis, inner) driven by position actuators ``act_tilt_x`` and
``act_tilt_y`` with pinned gains, and adds two cameras (``top``: straight down,
north up; ``eye``: oblique, from where an iCub head would be), a light and a
grey table. `BallMazeWorld` steps it, reads the ball in the board frame, runs
the thesis's macro action (tilt, wait until the ball rests or a timeout, level)
and renders off-screen. No Gymnasium in here.

Sign convention: a tilt "towards" direction ``(d_row, d_col)`` lowers that side
of the board, so the ball rolls that way: board-frame downhill direction
``(dx, dy) = (d_col, -d_row)``; ``tilt_y = +angle * dx``, ``tilt_x = -angle * dy``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .board import HIDDEN_GROUP, MARKER_NAMES, BoardGeometry, board_geometry, build_board, hold_in_pocket
from .layout import Cell, Maze

TILT_LIMIT_DEG = 10.0
# Position-servo gains, tuned for the default 0.30 m board (about 0.5 kg,
# 0.004 kg m^2 about either tilt axis): a 5 degree step settles within 2 % in
# about 0.25 s without overshoot. Pinned: tests/test_board.py checks the step.
TILT_KP = 10.0  # N m / rad
TILT_KV = 0.5  # N m s / rad
# s. Chosen by measurement (scripts/bench_ballmaze.py, tests/test_board.py):
# with servo targets jumping between random tilt extremes every 0.05 s for
# 1500 s, 5 ms and 6.25 ms never put the ball's centre in a wall cell, 8.3 ms
# did (37 steps); the MDP agreement is 0.926 at 5 ms, 0.923 at 6.5 ms, 0.921
# at 8.3 ms. 6.25 ms is 1.25x cheaper than 5 ms, and 8 steps make a 0.05 s
# control step.
TIMESTEP = 0.00625
MOUNT_HEIGHT = 0.80  # m, table top to tilt axes
OFFSCREEN = (1280, 960)  # largest render size

CAMERAS = {
    # name: (azimuth, elevation, distance, roll) about the board centre, degrees / metres
    "top": (90.0, -90.0, 0.42, 0.0),
    "eye": (90.0, -55.0, 0.48, 0.0),
}


def camera_pose(lookat, distance: float, azimuth: float, elevation: float, roll: float = 0.0):
    """World position and quaternion (w, x, y, z) of a camera, MuJoCo's free-camera convention.

    The camera looks from ``lookat - distance * forward`` along ``forward =
    (cos az cos el, sin az cos el, sin el)`` (degrees); ``roll`` turns the image
    about the viewing axis (positive: counter-clockwise on screen).
    """
    if distance <= 0:
        raise ValueError(f"camera distance must be > 0, got {distance}")
    az, el, ro = (math.radians(v) for v in (azimuth, elevation, roll))
    fwd = np.array([math.cos(az) * math.cos(el), math.sin(az) * math.cos(el), math.sin(el)])
    right = np.array([math.sin(az), -math.cos(az), 0.0])  # fwd x z, normalised, never degenerate
    up = np.cross(right, fwd)
    right, up = math.cos(ro) * right + math.sin(ro) * up, -math.sin(ro) * right + math.cos(ro) * up
    mat = np.stack([right, up, -fwd], axis=1)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.ravel())
    return np.asarray(lookat, dtype=float) - distance * fwd, quat


def scene_spec(maze: Maze, *, timestep: float = TIMESTEP, kp: float = TILT_KP, kv: float = TILT_KV,
               tilt_limit_deg: float = TILT_LIMIT_DEG, **board_kwargs) -> tuple[mujoco.MjSpec, BoardGeometry]:
    """The board on its tilt mount with cameras and a light; see the module docstring."""
    if not 0.0 < timestep <= 0.01:
        raise ValueError(f"timestep must lie in (0, 0.01] s, got {timestep}")
    if not 0.0 < tilt_limit_deg <= 30.0:
        raise ValueError(f"tilt_limit_deg must lie in (0, 30], got {tilt_limit_deg}")
    geo = board_geometry(maze, **board_kwargs)
    spec = mujoco.MjSpec()
    spec.modelname = "ball_maze"
    spec.compiler.degree = False  # joint ranges below are radians
    spec.option.timestep = timestep
    # Semi-implicit Euler (joint damping, hence the ball's rolling drag, is
    # integrated implicitly): the servo's kv * dt / I is about 0.7, well inside
    # explicit stability, and a step costs 40 % less than with implicitfast.
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.iterations = 20
    spec.option.ls_iterations = 10
    # The mount, board and ball are one kinematic tree, hence one constraint
    # island: island discovery only costs time (6 % of a step, same trajectories).
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_ISLAND
    spec.visual.global_.offwidth, spec.visual.global_.offheight = OFFSCREEN
    spec.visual.quality.shadowsize = 2048
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    world = spec.worldbody
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.0, 1.0, 0.05],
                   rgba=[0.55, 0.55, 0.58, 1.0], contype=0, conaffinity=0)
    world.add_light(name="sun", pos=[0.3, -0.3, MOUNT_HEIGHT + 1.2], dir=[-0.25, 0.25, -1.0],
                    diffuse=[0.55, 0.55, 0.55], specular=[0.0, 0.0, 0.0], castshadow=False)
    lim = math.radians(tilt_limit_deg)
    mount = world.add_body(name="mount", pos=[0.0, 0.0, MOUNT_HEIGHT])
    gimbal = mount.add_body(name="gimbal")
    gimbal.add_joint(name="tilt_x", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1, 0, 0], range=[-lim, lim],
                     limited=mujoco.mjtLimited.mjLIMITED_TRUE, armature=1e-4)
    gimbal.add_geom(name="gimbal_ring", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], pos=[0, 0, -0.03],
                    rgba=[0.3, 0.3, 0.32, 1], contype=0, conaffinity=0, mass=0.05)
    holder = gimbal.add_body(name="holder")
    holder.add_joint(name="tilt_y", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], range=[-lim, lim],
                     limited=mujoco.mjtLimited.mjLIMITED_TRUE, armature=1e-4)
    holder.add_geom(name="holder_post", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], pos=[0, 0, -0.03],
                    rgba=[0.3, 0.3, 0.32, 1], contype=0, conaffinity=0, mass=0.05)
    holder.add_site(name="board_mount", pos=[0, 0, 0], group=HIDDEN_GROUP)
    # The same part `board_spec` returns, built in place; with the spec at hand
    # its contacts are explicit pairs (same contacts, a 1.4x cheaper step).
    board = build_board(holder, geo, spec=spec)
    # A counterbalanced mount: gravity on the board (not on the ball) is
    # compensated, so the position servos hold any tilt without offset.
    for body in (gimbal, holder, board):
        body.gravcomp = 1.0
    for joint in ("tilt_x", "tilt_y"):
        act = spec.add_actuator(name=f"act_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=kv)
        act.ctrlrange = [-lim, lim]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    centre = [0.0, 0.0, MOUNT_HEIGHT]
    for name, (az, el, dist, roll) in CAMERAS.items():
        pos, quat = camera_pose(centre, dist, az, el, roll)
        world.add_camera(name=name, pos=list(pos), quat=list(quat), fovy=45.0)
    return spec, geo


def _segment_hits_square(x0: float, y0: float, x1: float, y1: float, h: float) -> bool:
    """Does the segment (x0, y0)-(x1, y1) meet the square |x|, |y| < h? (slab test)"""
    t0, t1 = 0.0, 1.0
    for p, d in ((x0, x1 - x0), (y0, y1 - y0)):
        if d == 0.0:
            if not -h < p < h:
                return False
            continue
        ta, tb = (-h - p) / d, (h - p) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 >= t1:
            return False
    return True


@dataclass
class MacroResult:
    """What one macro tilt did."""

    rest_cell: Cell
    path: list = field(default_factory=list)  # cells the ball's centre passed through
    captured: bool = False
    settled: bool = True  # False: the wait timed out with the ball still moving
    duration: float = 0.0  # simulated seconds


class BoardBall:
    """What every world that holds the board shares: placing the ball, the goal
    pocket's catch, the board frame and cached off-screen rendering. Used by `BallMazeWorld` (two-axis mount)
    and `robomaze.robot.scene.IcubBoardWorld` (the iCub's hand).

    The world provides ``model``, ``data``, ``geo`` (`BoardGeometry`), ``maze``,
    the ball's slide joints' addresses ``_qb`` / ``_vb`` (x, y, z), its rotation
    joint's ``_qrot`` / ``_vrot`` (or None), the board body id ``_board``,
    ``ball_cell`` and a ``_renderers`` dict.
    """

    def set_ball(self, xy, vel=(0.0, 0.0)) -> None:
        """Place the ball on the floor at board-frame ``xy`` (m) with velocity ``vel`` (m/s)."""
        xy = np.asarray(xy, dtype=float)
        if not self.geo.inside_grid(xy):
            raise ValueError(f"ball position {tuple(xy)} lies outside the maze area")
        cell = self.geo.cell_of(xy)
        if self.maze.walls[cell]:
            raise ValueError(f"ball position {tuple(xy)} lies inside wall cell {cell}")
        d = self.data
        self._held = cell == self.maze.goal
        hold_in_pocket(self.model, self.geo, hold=self._held)
        d.qpos[self._qb] = [xy[0], xy[1], self.geo.ball_radius]
        d.qvel[self._vb] = [vel[0], vel[1], 0.0]
        if self._qrot is not None:
            d.qpos[self._qrot:self._qrot + 4] = [1, 0, 0, 0]
            d.qvel[self._vrot:self._vrot + 3] = 0.0
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def board_to_world(self, points) -> np.ndarray:
        p = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(self.geo.origin)
        rot = self.data.xmat[self._board].reshape(3, 3)
        return p @ rot.T + self.data.xpos[self._board]

    def capture_check(self) -> bool:
        """Close the pocket's catch if the ball's centre is over the goal cell; True when caught.

        The tilt MDP's rule: captured the moment the ball enters the goal cell,
        even mid-roll. Once caught it stays in the goal cell at every tilt (tested).
        """
        if self.ball_cell != self.maze.goal:
            return False
        if not self._held:
            hold_in_pocket(self.model, self.geo, hold=True)
            self._held = True
        return True

    def _render_view(self, camera: str, width: int, height: int, scene_option, *, shadows: bool = False):
        """Render from ``camera`` with one cached off-screen renderer per size."""
        w, h = int(width), int(height)
        if not (1 <= w <= OFFSCREEN[0] and 1 <= h <= OFFSCREEN[1]):
            raise ValueError(f"render size {w}x{h} outside 1x1 .. {OFFSCREEN[0]}x{OFFSCREEN[1]}")
        r = self._renderers.get((w, h))
        if r is None:
            r = self._renderers[(w, h)] = mujoco.Renderer(self.model, height=h, width=w)
        r.update_scene(self.data, camera=camera, scene_option=scene_option)
        self._decorate_scene(r.scene)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return r.render().copy()

    def _decorate_scene(self, scene) -> None:
        """Add render-only geoms to a frame's scene (none here; the labyrinth draws its holes)."""

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderers"] = {}  # GL contexts do not pickle; rebuilt on demand
        return state


class BallMazeWorld(BoardBall):
    """One maze board on its mount: step, tilt, read the ball, render.

    ``tilt_deg`` is the tilt of each active axis in a macro action (a diagonal
    tilt tilts both axes). ``max_wait`` bounds the wait for the ball to rest.
    """

    def __init__(self, maze: Maze, *, timestep: float = TIMESTEP, tilt_deg: float = 6.0, max_wait: float = 3.0,
                 rest_speed: float = 0.01, tilt_limit_deg: float = TILT_LIMIT_DEG, diagonal_ratio: float = 1.0,
                 ramp_time: float = 0.25, **board_kwargs):
        if not 0.0 < tilt_deg <= tilt_limit_deg:
            raise ValueError(f"tilt_deg must lie in (0, {tilt_limit_deg}], got {tilt_deg}")
        if max_wait <= 0:
            raise ValueError(f"max_wait must be > 0 s, got {max_wait}")
        spec, self.geo = scene_spec(maze, timestep=timestep, tilt_limit_deg=tilt_limit_deg, **board_kwargs)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.maze = maze
        self.tilt_rad = math.radians(tilt_deg)
        self.tilt_limit = math.radians(tilt_limit_deg)
        self.max_wait, self.rest_speed = float(max_wait), float(rest_speed)
        if not 0.0 < diagonal_ratio <= 1.0:
            raise ValueError(f"diagonal_ratio must lie in (0, 1], got {diagonal_ratio}")
        self.diagonal_ratio = float(diagonal_ratio)
        if not 0.0 < ramp_time <= 2.0:
            raise ValueError(f"ramp_time must lie in (0, 2] s, got {ramp_time}")
        self.ramp_time = float(ramp_time)
        m = self.model
        self._qb = np.array([m.joint(n).qposadr[0] for n in ("ball_x", "ball_y", "ball_z")])
        self._vb = np.array([m.joint(n).dofadr[0] for n in ("ball_x", "ball_y", "ball_z")])
        rot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball_rot")
        self._qrot = int(m.jnt_qposadr[rot]) if rot >= 0 else None
        self._vrot = int(m.jnt_dofadr[rot]) if rot >= 0 else None
        self._qt = np.array([m.joint(n).qposadr[0] for n in ("tilt_x", "tilt_y")])
        # Contiguous slices for the hot getters (fancy indexing allocates twice).
        for idx in (self._qb, self._vb, self._qt):
            assert (np.diff(idx) == 1).all(), "ball and tilt joints must be contiguous"
        self._sqb = slice(int(self._qb[0]), int(self._qb[0]) + 2)
        self._svb = slice(int(self._vb[0]), int(self._vb[0]) + 2)
        self._sqt = slice(int(self._qt[0]), int(self._qt[0]) + 2)
        self._vt = np.array([m.joint(n).dofadr[0] for n in ("tilt_x", "tilt_y")])
        self._act = np.array([m.actuator(n).id for n in ("act_tilt_x", "act_tilt_y")])
        self._board = m.body("board").id
        self._h2, self._w2 = maze.shape[0] / 2.0, maze.shape[1] / 2.0
        self._inv_cell = 1.0 / self.geo.cell
        self._goal = tuple(maze.goal)
        self._goal_xy = tuple(float(v) for v in self.geo.cell_center(maze.goal))
        self._half_cell = self.geo.cell / 2.0
        self._renderers: dict = {}
        self._scene_option = mujoco.MjvOption()
        self._bind_views()
        self.reset()

    def _bind_views(self) -> None:
        # MjData hands out a new array view on every attribute read; the hot
        # getters keep one (rebuilt after unpickling: a pickled view is a copy).
        self._q, self._v = self.data.qpos, self.data.qvel

    # ------------------------------------------------------------------ state
    def reset(self, ball_xy=None) -> None:
        """Level board at rest, ball at rest at ``ball_xy`` (board frame; default: start cell centre)."""
        mujoco.mj_resetData(self.model, self.data)
        self.set_ball(self.geo.cell_center(self.maze.start) if ball_xy is None else ball_xy)

    @property
    def ball_xy(self) -> np.ndarray:
        """Ball centre in the board frame (x east, y north), metres."""
        return self.data.qpos[self._sqb].copy()

    @property
    def ball_z(self) -> float:
        return float(self.data.qpos[self._qb[2]])

    @property
    def ball_vel(self) -> np.ndarray:
        """Ball velocity in the board frame, m/s."""
        return self.data.qvel[self._svb].copy()

    @property
    def ball_cell(self) -> Cell:
        q, a = self._q, self._sqb.start
        # BoardGeometry.cell_of, inlined: this runs several times per control step.
        return (math.floor(self._h2 - float(q[a + 1]) * self._inv_cell),
                math.floor(float(q[a]) * self._inv_cell + self._w2))

    @property
    def ball_world(self) -> np.ndarray:
        return self.data.xpos[self.model.body("ball").id].copy()

    @property
    def tilt(self) -> np.ndarray:
        """Current (tilt_x, tilt_y) joint angles, radians."""
        return self.data.qpos[self._sqt].copy()

    @property
    def tilt_target(self) -> np.ndarray:
        return self.data.ctrl[self._act].copy()

    def set_tilt_target(self, tx: float, ty: float) -> None:
        """Servo targets (radians); outside the tilt limits raises ValueError."""
        for v in (tx, ty):
            if not abs(v) <= self.tilt_limit + 1e-12:
                raise ValueError(f"tilt target {v:.4f} rad exceeds the limit +-{self.tilt_limit:.4f} rad")
        self.data.ctrl[self._act] = [tx, ty]

    def tilt_for(self, direction, angle: float | None = None) -> tuple[float, float]:
        """Servo targets that roll the ball towards ``(d_row, d_col)``."""
        a = self.tilt_rad if angle is None else float(angle)
        dr, dc = direction
        h = self.diagonal_ratio if dr != 0 and dc != 0 else 1.0
        return a * float(dr), a * h * float(dc)

    def step(self, n: int = 1) -> None:
        mujoco.mj_step(self.model, self.data, nstep=int(n))

    def step_until_captured(self, n: int) -> bool:
        """``n`` physics steps in one call; True if the ball's centre entered the goal
        cell on the way (the straight segment between the two positions crosses it,
        which holds for the few millimetres a ball moves in a control step). A ball
        that crossed the cell is put to rest in the pocket."""
        return self.advance(n)[0]

    def advance(self, n: int) -> tuple[bool, Cell, Cell]:
        """`step_until_captured`, also returning the ball's cell before and after
        (the goal once captured): one call for the continuous env's hot path."""
        q, a = self._q, self._sqb.start
        inv, h2, w2 = self._inv_cell, self._h2, self._w2
        x0, y0 = q[a:a + 2].tolist()
        before = (math.floor(h2 - y0 * inv), math.floor(x0 * inv + w2))
        mujoco.mj_step(self.model, self.data, nstep=int(n))
        x1, y1 = q[a:a + 2].tolist()
        after = (math.floor(h2 - y1 * inv), math.floor(x1 * inv + w2))
        if after == self._goal:
            return self.capture_check(), before, after
        gx, gy = self._goal_xy
        hc = self._half_cell
        # Bounding-box reject first: the segment test is the costlier call.
        if ((x0 < gx - hc and x1 < gx - hc) or (x0 > gx + hc and x1 > gx + hc)
                or (y0 < gy - hc and y1 < gy - hc) or (y0 > gy + hc and y1 > gy + hc)):
            return False, before, after
        if _segment_hits_square(x0 - gx, y0 - gy, x1 - gx, y1 - gy, hc):
            self.set_ball((gx, gy))
            return self.capture_check(), before, self.ball_cell
        return False, before, after

    # ------------------------------------------------------------------ macro
    def macro_tilt(self, direction, *, on_frame=None, frame_dt: float = 1 / 15, check_dt: float = 0.01,
                   level_time: float = 0.2, offset=(0.0, 0.0)) -> MacroResult:
        """Tilt towards ``(d_row, d_col)``, wait until the ball rests (or ``max_wait``), level.

        The goal pocket captures the ball the moment its centre enters the goal
        cell (as in the tilt MDP); the board is still levelled afterwards.
        ``on_frame(world)`` is called every ``frame_dt`` simulated seconds.
        """
        t0 = self.time
        goal = self.maze.goal
        chunk = max(1, int(round(check_dt / self.model.opt.timestep)))
        fchunk = max(1, int(round(frame_dt / (chunk * self.model.opt.timestep)))) if on_frame else 0
        path = [self.ball_cell]
        captured = self.capture_check()
        settled = False
        ticks = 0

        ramp_from = self.tilt_target
        # offset: radians added to both servo targets (actuation noise, drawn by the caller)
        ramp_to = np.clip(np.array(self.tilt_for(direction)) + np.asarray(offset, dtype=float),
                          -self.tilt_limit, self.tilt_limit)
        ramp_t0 = t0

        def advance():
            nonlocal ticks, captured
            # Servo targets follow a smoothstep over ramp_time: a step target
            # would whip the board and fling the ball (Euler force).
            u = min(1.0, (self.time - ramp_t0) / self.ramp_time)
            self.data.ctrl[self._act] = ramp_from + (ramp_to - ramp_from) * (u * u * (3 - 2 * u))
            self.step(chunk)
            ticks += 1
            if fchunk and ticks % fchunk == 0:
                on_frame(self)
            cell = self.ball_cell
            if cell != path[-1]:
                path.append(cell)
            if not captured and self.capture_check():
                captured = True

        rest_ticks, need = 0, max(1, int(round(0.1 / (chunk * self.model.opt.timestep))))
        while not captured:
            advance()
            elapsed = self.time - t0
            if elapsed > self.ramp_time and float(np.hypot(*self.ball_vel)) < self.rest_speed:
                rest_ticks += 1
                if rest_ticks >= need:
                    settled = True
                    break
            else:
                rest_ticks = 0
            if elapsed >= self.max_wait:
                break
        ramp_from, ramp_to, ramp_t0 = self.tilt_target, np.zeros(2), self.time
        rest_ticks = 0
        # Level, then wait for the ball to rest on the level board (bounded).
        while self.time - ramp_t0 < self.ramp_time + level_time or (
                rest_ticks < need and self.time - ramp_t0 < self.ramp_time + self.max_wait):
            advance()
            slow = float(np.hypot(*self.ball_vel)) < self.rest_speed
            rest_ticks = rest_ticks + 1 if slow else 0
        settled = settled and rest_ticks >= need
        if captured:
            settled = True
        return MacroResult(rest_cell=goal if captured else self.ball_cell, path=path, captured=captured,
                           settled=settled, duration=self.time - t0)

    # ------------------------------------------------------------ ground truth
    def ground_truth(self) -> dict:
        """What the vision pipeline should recover, for tests and calibration."""
        d, m = self.data, self.model
        # mj_step leaves xpos one integration step behind qpos; bring them level.
        mujoco.mj_kinematics(m, d)
        rot = d.xmat[self._board].reshape(3, 3).copy()
        return {
            "maze": self.maze,
            "cell_size": self.geo.cell,
            "ball_radius": self.geo.ball_radius,
            "markers_board": self.geo.marker_positions(),
            "markers_world": np.array([d.site_xpos[m.site(n).id] for n in MARKER_NAMES]),
            "marker_names": MARKER_NAMES,
            "marker_radius": self.geo.marker_radius,
            "grid_corners_board": self.geo.grid_corners(),
            "grid_corners_world": self.board_to_world(self.geo.grid_corners()),
            "board_pos": d.xpos[self._board].copy(),
            "board_rot": rot,
            "ball_xy": self.ball_xy,
            "ball_world": self.ball_world,
            "ball_cell": self.ball_cell,
            "tilt": self.tilt,
        }

    def ball_in_wall(self) -> bool:
        """True when the ball's centre lies in a wall cell or outside the maze area."""
        xy = self.ball_xy
        if not self.geo.inside_grid(xy):
            return True
        return bool(self.maze.walls[self.geo.cell_of(xy)])

    # -------------------------------------------------------------- rendering
    def set_camera_pose(self, name: str, *, lookat=None, distance: float | None = None,
                        azimuth: float | None = None, elevation: float | None = None, roll: float | None = None,
                        fovy: float | None = None) -> None:
        """Move a named camera (world-fixed); unspecified values keep the defaults of `CAMERAS`."""
        cam = self.model.camera(name)  # raises KeyError naming the camera
        az0, el0, d0, r0 = CAMERAS.get(name, (90.0, -90.0, 0.4, 0.0))
        pos, quat = camera_pose([0.0, 0.0, MOUNT_HEIGHT] if lookat is None else lookat,
                                d0 if distance is None else distance, az0 if azimuth is None else azimuth,
                                el0 if elevation is None else elevation, r0 if roll is None else roll)
        self.model.cam_pos[cam.id] = pos
        self.model.cam_quat[cam.id] = quat
        if fovy is not None:
            if not 1.0 <= fovy <= 170.0:
                raise ValueError(f"fovy must lie in [1, 170] degrees, got {fovy}")
            self.model.cam_fovy[cam.id] = fovy
        self._refresh_views()

    def _refresh_views(self) -> None:
        # Fixed cameras and lights take their world pose from data, which mj_step
        # refreshes only at the next step.
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def set_lighting(self, *, diffuse: float | None = None, ambient: float | None = None, direction=None,
                     headlight: float | None = None) -> None:
        """Scene light intensities (grey levels in [0, 1]) and the sun's direction."""
        m, li = self.model, self.model.light("sun").id
        for label, v in (("diffuse", diffuse), ("ambient", ambient), ("headlight", headlight)):
            if v is not None and not 0.0 <= v <= 1.0:
                raise ValueError(f"{label} must lie in [0, 1], got {v}")
        if diffuse is not None:
            m.light_diffuse[li] = diffuse
        if ambient is not None:
            m.light_ambient[li] = ambient
        if headlight is not None:
            m.vis.headlight.diffuse[:] = headlight
        if direction is not None:
            v = np.asarray(direction, dtype=float)
            if v.shape != (3,) or np.linalg.norm(v) == 0:
                raise ValueError(f"light direction must be a non-zero 3-vector, got {direction!r}")
            m.light_dir[li] = v / np.linalg.norm(v)
        self._refresh_views()

    def render(self, camera: str = "top", width: int = 128, height: int = 128, *, shadows: bool = False) -> np.ndarray:
        """An RGB uint8 image (height, width, 3) from a named camera, shadows off by default."""
        if camera not in CAMERAS and mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise ValueError(f"unknown camera {camera!r}: expected one of {sorted(CAMERAS)}")
        return self._render_view(camera, width, height, self._scene_option, shadows=shadows)

    def __getstate__(self):
        state = super().__getstate__()
        state["_scene_option"] = None  # MjvOption does not pickle either
        state["_q"] = state["_v"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._scene_option = mujoco.MjvOption()
        self._bind_views()
