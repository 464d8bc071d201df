"""The iCub holding the maze board in its right hand, with an eye camera.

`icub_board_spec(maze)` builds one `mujoco.MjSpec`: the reduced iCub of
`robomaze.robot.model`, the board part of `robomaze.maze.board` (built with its
frame at the handle's grip point) fixed in the right hand by its handle, an eye
camera in the head, a scene camera, a light and a floor. `IcubBoardWorld` steps
it and runs the thesis's macro action with the arm: tilt by IK about the
board's centre, wait until the ball rests, level again (`robomaze.robot.tilt`).
Its interface mirrors `robomaze.maze.physics.BallMazeWorld` (``ball_xy``,
``ball_cell``, ``macro_tilt``, ``ground_truth``, ``render``). No Gymnasium here.

Geometry (robomaze's choices, iCub root frame: x backwards, y right, z up):

* The hand grips the handle bar palm down, the bar across the palm, the fingers
  towards the board, the hand rolled `GRIP_ROLL_DEG` about the bar (a flat
  iCub hand of this model has no finger joints; the grip is a rigid mount).
* The level board's centre sits at `BOARD_CENTER` (in front of the robot, below
  its eyes); its north points `BOARD_YAW_OFFSET_DEG` away from the eye's line of
  sight, the orientation in which the arm has the most room to tilt it
  (at least ~0.1 rad to every joint limit through all four diagonal tilts).
  The arm's level configuration is solved by IK from `HOME_SEED`.
* The iCubGazeboV2_7 model ships a head without eyes: the eye camera sits where
  the right eye would be, `EYE_POS` (on the face, 34 mm right of the midline),
  looks at the board's centre and is rolled so that the board's north is up in
  the image (the vision pipeline labels markers assuming an upright board).
"""

from __future__ import annotations

import math
from collections import deque

import mujoco
import numpy as np
import pinocchio as pin

from robomaze.maze.board import (HIDDEN_GROUP, MARKER_NAMES, BoardGeometry, board_geometry, build_board,
                                 damping_ratio_for_restitution, hold_in_pocket)
from robomaze.maze.layout import Cell, Maze
from robomaze.maze.physics import BoardBall, MacroResult

from . import model as rm
from .kinematics import ArmKinematics
from .tilt import BOARD_FRAME, TiltController
from .variation import EpisodeVariation

BASE_POS = (0.0, 0.0, 0.60)  # root_link (waist) height above the floor
BOARD_SIZE = 0.24  # m: an iCub-sized board (the physics board's default is 0.30)
BOARD_CENTER = (-0.34, 0.0, -0.10)  # root frame, level board
BOARD_YAW_OFFSET_DEG = 30.0
GRIP_ROLL_DEG = -30.0
PALM_TO_BAR = 0.011  # m from the hand frame's origin (palm) to the bar's axis
# The palm sits this far south of the bar (towards the robot), so that the
# fingers end on the handle's arm instead of lying over the maze in the eye's view.
PALM_SOUTH = 0.04
HOME_SEED = (-0.154, 0.894, 1.172, 1.466, 0.695, -0.094, 0.104)
EYE_POS = (-0.095, 0.034, 0.340)  # root frame
EYE_FOVY = 34.0
SCENE_CAMERA = dict(lookat=(-0.22, 0.02, 0.62), distance=1.2, azimuth=-35.0, elevation=-20.0)  # lookat: root frame
OFFSCREEN = (960, 720)
CAMERAS = ("eye", "scene")


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def grip_pose() -> pin.SE3:
    """The hand frame (``r_hand_dh_frame``) in the board frame whose origin is the grip point."""
    # Palm down (hand z = -board z), fingers north (hand x = board y), bar along hand y = board x.
    r0 = np.column_stack([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    rot = _rx(math.radians(GRIP_ROLL_DEG)) @ r0
    return pin.SE3(rot, -rot[:, 2] * PALM_TO_BAR - rot[:, 0] * PALM_SOUTH)


def board_center_in_hand(geo: BoardGeometry) -> pin.SE3:
    """The board centre's frame in the hand frame (fixed: the board is rigidly held)."""
    centre_in_board = pin.SE3(np.eye(3), -np.asarray(geo.origin, dtype=float))
    return grip_pose().inverse() * centre_in_board


def _look_rotation(eye, target, up_hint) -> np.ndarray:
    """MuJoCo camera axes (x right, y up, z backwards) looking from ``eye`` at ``target``."""
    fwd = np.asarray(target, dtype=float) - np.asarray(eye, dtype=float)
    fwd /= np.linalg.norm(fwd)
    up = np.asarray(up_hint, dtype=float) - np.dot(up_hint, fwd) * fwd
    up /= np.linalg.norm(up)
    right = np.cross(fwd, up)
    return np.column_stack([right, up, -fwd])


def _quat(rot: np.ndarray) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).ravel())
    return q.tolist()


def arm_setup(geo: BoardGeometry, *, base_pos=BASE_POS):
    """Kinematics with the ``board_center`` frame, the level configuration and the
    level board pose (world). Raises if the level pose cannot be reached."""
    kin = ArmKinematics(base_pos)
    kin.add_frame(BOARD_FRAME, rm.HAND_FRAME, board_center_in_hand(geo))
    base = np.asarray(base_pos, dtype=float)
    centre = base + np.asarray(BOARD_CENTER)
    eye = base + np.asarray(EYE_POS)
    view = centre - eye
    yaw = math.atan2(view[1], view[0]) + math.radians(BOARD_YAW_OFFSET_DEG)
    level = pin.SE3(_rz(yaw - math.pi / 2), centre)  # board +y (north) along yaw
    res = kin.ik(level, np.array(HOME_SEED), BOARD_FRAME, margin=0.05)
    if not res.success:
        raise RuntimeError(f"the level board pose is out of the arm's reach (errors {res.position_error:.2e} m, "
                           f"{res.rotation_error:.2e} rad)")
    return kin, res.q, level


# The servos that hold the board: the pinned arm gains (robomaze.robot.model) doubled in
# P and D. With the board's 0.52 kg carried by the joints, the pinned gains let the board's
# centre drift up to 3.8 mm along a tilt and leave 0.19 degrees of tilt 0.3 s after
# levelling; doubled, 1.6 mm and 0.07 degrees (measured on a 16x16 board, four diagonals),
# with torques of ~3 N m, well inside the 12 N m limit.
HOLDING_GAIN_SCALE = 2.0


def holding_gains() -> dict:
    return {k: (kp * HOLDING_GAIN_SCALE, kv * HOLDING_GAIN_SCALE, arm, damp)
            for k, (kp, kv, arm, damp) in rm.ARM_GAINS.items()}


def icub_board_spec(maze: Maze, *, base_pos=BASE_POS, board_size: float = BOARD_SIZE, **board_kwargs):
    """Robot + board + cameras. Returns ``(spec, geo, kin, q_level)``."""
    if "origin" in board_kwargs:
        raise ValueError("origin is fixed to 'handle' for a board held by the hand")
    geo = board_geometry(maze, board_size=board_size, origin="handle", **board_kwargs)
    kin, q_level, level = arm_setup(geo, base_pos=base_pos)
    # No gravity compensation anywhere: the arm carries its links and the board
    # through its joints; `IcubBoardWorld`'s servos hold them with integral action.
    spec = rm.icub_spec(base_pos=base_pos, gravcomp=False, gains=holding_gains())
    spec.modelname = "icub_ball_maze"
    # Solver settings of the physics board (robomaze.maze.physics), which the ball needs.
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.iterations = 20
    spec.option.ls_iterations = 10
    spec.visual.global_.offwidth, spec.visual.global_.offheight = OFFSCREEN
    spec.visual.quality.shadowsize = 0
    # Depth precision: the start pad lies 0.4 mm above the floor and z-fights at
    # the default clip planes (znear 0.01, zfar 50 model extents).
    spec.visual.map.znear = 0.03
    spec.visual.map.zfar = 4.0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    world = spec.worldbody
    world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2.0, 2.0, 0.05],
                   rgba=[0.42, 0.43, 0.47, 1.0], contype=0, conaffinity=0)
    world.add_light(name="sun", pos=[-0.6, 0.3, 2.2], dir=[0.2, -0.1, -1.0], diffuse=[0.55, 0.55, 0.55],
                    specular=[0.0, 0.0, 0.0], castshadow=False)
    # The board, fixed in the hand: its frame is the grip point.
    hand = spec.body(rm.HAND_FRAME)
    mount_pose = grip_pose().inverse()
    mount = hand.add_body(name="board_mount", pos=mount_pose.translation.tolist(), quat=_quat(mount_pose.rotation))
    build_board(mount, geo)
    # Eye camera: world pose from the level board, expressed in the (fixed) head frame.
    eye = np.asarray(base_pos, dtype=float) + np.asarray(EYE_POS)
    cam_rot = _look_rotation(eye, level.translation, level.rotation[:, 1])
    pin.forwardKinematics(kin.model, kin.data, q_level)
    head = kin.world_from_universe * pin.updateFramePlacement(kin.model, kin.data, kin.frame_id(rm.HEAD_BODY))
    local = head.inverse() * pin.SE3(cam_rot, eye)
    spec.body(rm.HEAD_BODY).add_camera(name="eye", pos=local.translation.tolist(), quat=_quat(local.rotation),
                                       fovy=EYE_FOVY)
    sc = SCENE_CAMERA
    az, el = math.radians(sc["azimuth"]), math.radians(sc["elevation"])
    fwd = np.array([math.cos(az) * math.cos(el), math.sin(az) * math.cos(el), math.sin(el)])
    look = np.asarray(base_pos, dtype=float) + np.asarray(sc["lookat"]) - [0.0, 0.0, BASE_POS[2]]
    pos = look - sc["distance"] * fwd
    world.add_camera(name="scene", pos=pos.tolist(), quat=_quat(_look_rotation(pos, look, [0, 0, 1])), fovy=45.0)
    return spec, geo, kin, q_level


class IcubBoardWorld(BoardBall):
    """The iCub and its board: reset, macro tilts by the arm, ground truth, rendering.

    ``tilt_deg`` per board axis (a diagonal tilt turns the board by ``tilt_deg *
    sqrt(1 + diagonal_ratio**2)``), ``move_time`` per arm motion (tilt, and back to level),
    ``max_wait`` for the ball to rest, ``rest_speed`` the speed under which it
    counts as resting (for 0.1 s). The arm's targets are updated every
    ``control_dt`` (100 Hz, the rate of iCub's position-direct interface).

    The servos: MuJoCo position actuators (P and D, `robomaze.robot.model.ARM_GAINS`,
    torque-limited to ``forcerange``) plus an integral term run at the control rate,
    ``integral_gain`` (1/s): the command sent is ``target - bias + integral_gain *
    integral(target - measured)``, wound up to at most ``integral_limit`` rad. Nothing
    compensates gravity: the integral term holds the board's weight, as iCub's PID
    position loops do. `reset` starts the integrator where a servo holding the level
    board at rest has settled (the static torque at that pose), so an episode starts
    with the board level and still.

    ``rolling`` (Coulomb rolling resistance coefficient, BRIO-like 0.0012) and
    ``restitution`` (wall restitution, 0.11) are the nominal ball; ``ball_drag``
    (1/s, 0: none) keeps the physics board's viscous drag as an option.
    `apply_variation` puts one episode's drawn deviations in (`robomaze.robot.variation`).
    """

    def __init__(self, maze: Maze, *, tilt_deg: float = 6.0, diagonal_ratio: float = 1.0, move_time: float = 0.5,
                 max_wait: float = 3.0,
                 rest_speed: float = 0.01, settle_time: float = 0.3, control_dt: float = 0.01,
                 rolling: float = 0.0012, restitution: float = 0.11, ball_drag: float = 0.0,
                 integral_gain: float = 10.0, integral_limit: float = 0.2,
                 board_size: float = BOARD_SIZE, **board_kwargs):
        if max_wait <= 0:
            raise ValueError(f"max_wait must be > 0 s, got {max_wait}")
        if settle_time < 0:
            raise ValueError(f"settle_time must be >= 0 s, got {settle_time}")
        if not 0.0 < control_dt <= 0.05:
            raise ValueError(f"control_dt must lie in (0, 0.05] s, got {control_dt}")
        if rolling < 0 or ball_drag < 0:
            raise ValueError(f"rolling and ball_drag must be >= 0, got {rolling}, {ball_drag}")
        if integral_gain < 0 or integral_limit <= 0:
            raise ValueError(f"integral_gain must be >= 0 and integral_limit > 0, got {integral_gain}, "
                             f"{integral_limit}")
        self.control_dt = float(control_dt)
        spec, self.geo, self.kin, self.q_level = icub_board_spec(maze, board_size=board_size, **board_kwargs)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.maze = maze
        self.controller = TiltController(self.kin, self.q_level, tilt_deg=tilt_deg, move_time=move_time,
                                         diagonal_ratio=diagonal_ratio)
        self.max_wait, self.rest_speed, self.settle_time = float(max_wait), float(rest_speed), float(settle_time)
        self.integral_gain, self.integral_limit = float(integral_gain), float(integral_limit)
        m = self.model
        self._qa, self._act = rm.arm_qpos_adr(m), rm.arm_actuators(m)
        self._va = rm.arm_dof_adr(m)
        self._kp = np.array([m.actuator_gainprm[a, 0] for a in self._act])
        # Velocity feedforward: a P-D servo following a moving target lags by kv/kp times
        # its speed; the command leads by as much (otherwise the integrator winds up on that lag).
        self._lead = np.array([-m.actuator_biasprm[a, 2] for a in self._act]) / self._kp
        # Commands are targets beyond which the joint limits stop the arm anyway:
        # the integral term may push a command past a limit by its wind-up bound.
        m.actuator_ctrlrange[self._act] += np.array([-1.0, 1.0]) * self.integral_limit
        self._qb = np.array([m.joint(n).qposadr[0] for n in ("ball_x", "ball_y", "ball_z")])
        self._vb = np.array([m.joint(n).dofadr[0] for n in ("ball_x", "ball_y", "ball_z")])
        rot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball_rot")  # only in the board's "spin" model
        self._qrot = int(m.jnt_qposadr[rot]) if rot >= 0 else None
        self._vrot = int(m.jnt_dofadr[rot]) if rot >= 0 else None
        self._board = m.body("board").id
        self._qbx, self._qby = int(self._qb[0]), int(self._qb[1])
        self._h2, self._w2, self._cell = maze.shape[0] / 2.0, maze.shape[1] / 2.0, float(self.geo.cell)
        self._centre_site = m.site("board_center").id
        self._ball_mass = float(m.body_mass[m.body("ball").id])
        self._walls = np.array([g for g in range(m.ngeom) if (m.geom(g).name or "").startswith(("wall", "rim"))])
        self._eye = m.camera("eye").id
        self._eye_nominal = (m.cam_pos[self._eye].copy(), m.cam_quat[self._eye].copy())
        self.nominal = EpisodeVariation.nominal({"rolling": float(rolling), "restitution": float(restitution)})
        self.ball_drag = float(ball_drag)
        self._renderers: dict = {}
        self.last_stats: dict = {}
        self.apply_variation(self.nominal)

    # ------------------------------------------------------------ variation
    def apply_variation(self, var: EpisodeVariation) -> None:
        """Use one episode's deviations (servo bias, noise and latency, the ball's rolling
        resistance and the walls' restitution, the eye camera's pose) and `reset`."""
        m = self.model
        self.variation = var
        g = float(np.linalg.norm(m.opt.gravity))
        for adr in self._vb[:2]:
            m.dof_frictionloss[adr] = var.rolling * self._ball_mass * g
            m.dof_damping[adr] = self.ball_drag * self._ball_mass
        # MuJoCo mixes the ball's (damping ratio 1) and the wall's solref half and half;
        # the wall's ratio is set so that the mixed contact has the restitution's ratio.
        zeta = 2.0 * damping_ratio_for_restitution(var.restitution) - 1.0
        if zeta <= 0:
            raise ValueError(f"restitution {var.restitution} is beyond what a wall contact can give here")
        m.geom_solref[self._walls, 1] = zeta
        pos, quat = self._eye_nominal
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        m.cam_pos[self._eye] = pos + rot.reshape(3, 3) @ var.camera_offset
        dq = np.zeros(4)
        mujoco.mju_axisAngle2Quat(dq, var.camera_rotvec if np.any(var.camera_rotvec) else np.array([0.0, 0, 1]),
                                  float(np.linalg.norm(var.camera_rotvec)))
        q = np.zeros(4)
        mujoco.mju_mulQuat(q, quat, dq)
        m.cam_quat[self._eye] = q
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, ball_xy=None) -> None:
        """Arm holding the level pose, at rest, its servos settled; ball at rest at
        ``ball_xy`` (board frame; default start)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        bias = self.variation.servo_bias
        # The servo believes it holds q_level: the joints sit at q_level - bias.
        d.qpos[self._qa] = self.q_level - bias
        self.set_ball(self.geo.cell_center(self.maze.start) if ball_xy is None else ball_xy)
        mujoco.mj_forward(m, d)
        # The settled integrator: its term carries the static joint torques at this pose.
        held = d.qfrc_bias[self._va] / self._kp
        ki = self.integral_gain
        self._integral = held / ki if ki > 0 else np.zeros(7)
        self._cmd = self.q_level.copy()
        self._pipe = deque([self._cmd.copy()] * (self.variation.latency_steps + 1))
        self._last = self._cmd.copy()
        d.ctrl[self._act] = self.q_level - bias + (ki * self._integral if ki > 0 else 0.0)

    def servo(self, target=None) -> None:
        """One control period's command: ``target`` (or the last one), delayed by the
        episode's latency, through the servo's bias and integral term."""
        if target is not None:
            self._cmd = np.asarray(target, dtype=float)
        self._pipe.append(self._cmd)
        desired = self._pipe.popleft()
        lead = self._lead * (desired - self._last) / self.control_dt
        self._last = desired
        bias = self.variation.servo_bias
        d = self.data
        if self.integral_gain > 0:
            measured = d.qpos[self._qa] + bias
            # Conditional integration (anti-windup): the term integrates only while the
            # command holds still; along a moving command it would wind up on the
            # servo's transient lag and overshoot the tilt.
            moving = float(np.abs(lead).max()) > 0.0
            self._integral = self._integral if moving else np.clip(self._integral + (desired - measured) * self.control_dt,
                                     -self.integral_limit / self.integral_gain,
                                     self.integral_limit / self.integral_gain)
            d.ctrl[self._act] = desired - bias + lead + self.integral_gain * self._integral
        else:
            d.ctrl[self._act] = desired - bias + lead

    _STATE = mujoco.mjtState.mjSTATE_INTEGRATION

    def get_state(self):
        """The full integration state (time, qpos, qvel, ctrl, warm start, ...), the pocket's catch
        and the servos' state (integrator, command, latency line)."""
        buf = np.empty(mujoco.mj_stateSize(self.model, self._STATE))
        mujoco.mj_getState(self.model, self.data, buf, self._STATE)
        return buf, self._held, (self._integral.copy(), self._cmd.copy(), [p.copy() for p in self._pipe], self._last.copy())

    def set_state(self, state) -> None:
        """Restore a `get_state` snapshot: the simulation continues exactly as it did from there."""
        buf, held, (integral, cmd, pipe, last) = state
        mujoco.mj_setState(self.model, self.data, np.asarray(buf), self._STATE)
        self._held = bool(held)
        self._integral, self._cmd, self._pipe = integral.copy(), cmd.copy(), deque(p.copy() for p in pipe)
        self._last = last.copy()
        hold_in_pocket(self.model, self.geo, hold=self._held)
        mujoco.mj_forward(self.model, self.data)

    @property
    def ball_xy(self) -> np.ndarray:
        return self.data.qpos[self._qb[:2]].copy()

    @property
    def ball_vel(self) -> np.ndarray:
        return self.data.qvel[self._vb[:2]].copy()

    @property
    def ball_cell(self) -> Cell:
        # BoardGeometry.cell_of's arithmetic, inlined (the same floats): this runs every
        # control period of every macro tilt, on the planner's twin too.
        q = self.data.qpos
        x, y = float(q[self._qbx]), float(q[self._qby])
        return int(math.floor(self._h2 - y / self._cell)), int(math.floor(x / self._cell + self._w2))

    @property
    def arm_q(self) -> np.ndarray:
        return self.data.qpos[self._qa].copy()

    @property
    def board_center(self) -> np.ndarray:
        return self.data.site_xpos[self._centre_site].copy()

    def board_tilt_deg(self) -> float:
        """Angle between the board's normal and the vertical, degrees."""
        z = self.data.xmat[self._board].reshape(3, 3)[:, 2]
        return float(np.degrees(np.arccos(np.clip(z[2], -1.0, 1.0))))

    def step(self, n: int = 1) -> None:
        mujoco.mj_step(self.model, self.data, nstep=int(n))

    # ------------------------------------------------------------------ macro
    def macro_tilt(self, direction, *, on_frame=None, frame_dt: float = 1 / 15, joint_error=None) -> MacroResult:
        """Tilt towards ``(d_row, d_col)`` with the arm, wait until the ball rests
        (or ``max_wait``), level. ``joint_error`` (7 rad, optional): this action's
        servo tracking error, faded in with the tilt and out with the levelling.
        ``last_stats`` then holds the phase durations, the board centre's largest
        drift, the largest tilt reached and the largest joint torque."""
        m, d = self.model, self.data
        dt = m.opt.timestep
        chunk = max(1, int(round(self.control_dt / dt)))
        cdt = chunk * dt
        goal = self.maze.goal
        out = self.controller.tilt_trajectory(direction)
        back = self.controller.level_trajectory(direction)
        t0 = self.time
        c0 = self.board_center
        path = [self.ball_cell]
        # "normal_z": the lowest vertical component of the board's normal so far; the largest
        # tilt is its arccos, taken once at the end (arccos falls monotonically).
        state = {"captured": self.capture_check(), "drift": 0.0, "normal_z": 1.0, "next_frame": t0}
        xmat = d.xmat

        err = None if joint_error is None else np.asarray(joint_error, dtype=float)
        if err is not None and err.shape != (7,):
            raise ValueError(f"joint_error must have 7 entries (one per arm joint), got shape {err.shape}")
        state["torque"] = 0.0

        def advance(target=None, traj=None, t=0.0):
            # One control period: new servo targets, then `chunk` physics steps.
            if target is not None and err is not None:
                frac = traj.angle(t) / traj.tilt if traj.tilt else 0.0
                target = target + err * frac
            self.servo(target)
            mujoco.mj_step(m, d, nstep=chunk)
            state["torque"] = max(state["torque"], float(np.abs(d.actuator_force[self._act]).max()))
            cell = self.ball_cell
            if cell != path[-1]:
                path.append(cell)
            if not state["captured"] and self.capture_check():
                state["captured"] = True
            state["drift"] = max(state["drift"], float(np.linalg.norm(self.board_center - c0)))
            state["normal_z"] = min(state["normal_z"], float(xmat[self._board, 8]))
            if on_frame is not None and self.time >= state["next_frame"] - 1e-9:
                state["next_frame"] += frame_dt
                on_frame(self)

        n_move = int(round(out.duration / cdt))
        for i in range(1, n_move + 1):
            advance(out(i * cdt), out, i * cdt)
        t_tilted = self.time
        settled, rest = False, 0
        need = max(1, int(round(0.1 / cdt)))
        while not state["captured"] and self.time - t_tilted < self.max_wait - 1e-9:
            advance()
            if float(np.hypot(*self.ball_vel)) < self.rest_speed:
                rest += 1
                if rest >= need:
                    settled = True
                    break
            else:
                rest = 0
        t_wait = self.time
        for i in range(1, n_move + 1):
            advance(back(i * cdt), back, i * cdt)
        for _ in range(int(round(self.settle_time / cdt))):
            advance()
        captured = state["captured"]
        self.last_stats = {"tilt_s": t_tilted - t0, "wait_s": t_wait - t_tilted, "level_s": self.time - t_wait,
                           "duration_s": self.time - t0, "centre_drift_m": state["drift"],
                           "max_tilt_deg": float(np.degrees(np.arccos(np.clip(state["normal_z"], -1.0, 1.0)))),
                           "max_torque_nm": state["torque"],
                           "settled": settled or captured}
        return MacroResult(rest_cell=goal if captured else self.ball_cell, path=path, captured=captured,
                           settled=settled or captured, duration=self.time - t0)

    # ------------------------------------------------------------ ground truth
    def ground_truth(self) -> dict:
        d, m = self.data, self.model
        return {
            "maze": self.maze,
            "cell_size": self.geo.cell,
            "ball_radius": self.geo.ball_radius,
            "markers_world": np.array([d.site_xpos[m.site(n).id] for n in MARKER_NAMES]),
            "marker_names": MARKER_NAMES,
            "grid_corners_world": self.board_to_world(self.geo.grid_corners()),
            "board_rot": d.xmat[self._board].reshape(3, 3).copy(),
            "ball_xy": self.ball_xy,
            "ball_cell": self.ball_cell,
            "arm_q": self.arm_q,
        }

    # -------------------------------------------------------------- rendering
    def scene_option(self, camera: str) -> mujoco.MjvOption:
        """The eye camera skips the robot's body group (it only needs the board and the hand)."""
        opt = mujoco.MjvOption()
        if camera == "eye":
            opt.geomgroup[rm.BODY_GROUP] = 0
        opt.geomgroup[HIDDEN_GROUP] = 0
        return opt

    def project(self, camera: str, points, width: int, height: int) -> np.ndarray:
        """Pixel coordinates (x right, y down) of world ``points`` in a named camera."""
        cid = self.model.camera(camera).id
        pos = self.data.cam_xpos[cid]
        rot = self.data.cam_xmat[cid].reshape(3, 3)
        p = (np.atleast_2d(points) - pos) @ rot  # camera frame: x right, y up, -z forward
        f = 0.5 * height / math.tan(math.radians(self.model.cam_fovy[cid]) / 2)
        return np.column_stack([width / 2 + f * p[:, 0] / -p[:, 2], height / 2 - f * p[:, 1] / -p[:, 2]])

    def render(self, camera: str = "eye", width: int = 320, height: int = 240) -> np.ndarray:
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}: expected one of {CAMERAS}")
        return self._render_view(camera, width, height, self.scene_option(camera))
