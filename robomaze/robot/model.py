"""The iCub from `icub-models` in MuJoCo, reduced to the right arm that tilts the board.

The URDF of ``iCubGazeboV2_7`` and its STL meshes are read straight from the
installed ``icub-models`` package (CC BY-SA 4.0, see robomaze/assets/icub/README.md);
nothing of it is copied into this repository. `icub_spec` returns an `mujoco.MjSpec`
with

* the base (``root_link``) and the torso fixed in the world: every joint other than
  the seven right-arm joints is deleted, which locks it at its zero position (the
  same reduction `robomaze.robot.kinematics` makes in Pinocchio);
* the seven right-arm joints with armature, damping and position actuators whose
  gains are pinned in `ARM_GAINS` (tests check them and the behaviour they give);
* actuator torque limits ``forcerange`` of +-`ARM_TORQUE_LIMIT` (12 N m, cited there);
* optional gravity compensation of the arm's own links (``gravcomp=True``, the
  bare-arm default used by the model tests). The scene with the board
  (`robomaze.robot.scene`) turns it off: there the arm carries its links and the
  board through its joints and the servos' integral action holds the pose
  (`IcubBoardWorld`), as the real iCub's PID position loops do;
* no robot contacts at all: the URDF's collision meshes overlap at every joint
  and, when they touch, the whole body goes unstable (REFERENCES.md). Robot geoms
  get ``contype = conaffinity = 0``. Nothing is lost: the board is rigidly held
  (a child body of the hand) and its ball is caged by rim and lid and collides
  with the board only (robomaze.maze.board's collision bits);
* the dark-red shells (rgba 0.635 0.137 0.114 in the URDF) recoloured light grey,
  because the vision pipeline looks for red markers and a red ball;
* geom groups: `BODY_GROUP` for the trunk, head, legs and upper arm,
  `HAND_GROUP` for the forearm and hand. A camera that only needs the board and
  the hand renders with `BODY_GROUP` switched off, which is most of the triangles.

Frames: MuJoCo's world is the URDF's ``root_link`` frame shifted by ``base_pos``
(iCub convention: x backwards, y to the robot's right, z up; the robot looks
along -x).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

MODEL_NAME = "iCubGazeboV2_7"
ARM_JOINTS = ("r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow",
              "r_wrist_prosup", "r_wrist_pitch", "r_wrist_yaw")
HAND_BODY = "r_hand"
HAND_FRAME = "r_hand_dh_frame"  # iKin's end-effector frame, a body of the URDF
ROOT_BODY = "root_link"
HEAD_BODY = "head"
# First body below the torso that moves with the arm.
ARM_ROOT_BODY = "r_shoulder_1"
# Bodies from here down belong to the hand group (visible to the eye camera).
HAND_GROUP_BODIES = ("r_elbow_1", "r_forearm", "r_forearm_dh_frame", "r_wrist_1", "r_hand", "r_hand_dh_frame")

BODY_GROUP = 1
HAND_GROUP = 2

# Light-grey covers and a darker grey for the mechanics: nothing on the robot may
# pass for a red marker or the red ball (HSV saturation of both well under 0.2).
SHELL_RGBA = (0.86, 0.86, 0.84, 1.0)
MECHANICS_RGBA = (0.60, 0.61, 0.64, 1.0)
_URDF_SHELL_RGBA = (0.635, 0.137, 0.114)

# Pinned gains, per joint: (kp [N m/rad], kv [N m s/rad], armature [kg m^2], damping [N m s/rad]).
# Tuned here (tests/test_robot_model.py): with gravity compensation every joint
# tracks a 0.2 rad step to within 3 % after 0.5 s, overdamped (no overshoot beyond
# 2 %); the wrist gains carry the board's inertia. A 2 ms step with implicitfast
# integration is stable with margin for all of them.
ARM_GAINS: dict[str, tuple[float, float, float, float]] = {
    "r_shoulder_pitch": (60.0, 6.0, 0.02, 0.5),
    "r_shoulder_roll": (60.0, 6.0, 0.02, 0.5),
    "r_shoulder_yaw": (40.0, 4.0, 0.02, 0.5),
    "r_elbow": (40.0, 4.0, 0.02, 0.5),
    "r_wrist_prosup": (20.0, 2.0, 0.01, 0.2),
    "r_wrist_pitch": (20.0, 2.0, 0.01, 0.2),
    "r_wrist_yaw": (20.0, 2.0, 0.01, 0.2),
}
TIMESTEP = 0.002
# Joint torque limits [N m] (actuator ``forcerange``). The URDF's effort="50000" is a
# placeholder; IIT's figure for the arms is 12 N m ("arms-max-torque: 12", D. Pucci in
# robotology/community#186, the maximum desired joint torque used in torque-controlled
# experiments on iCub). The wrist joints are driven by smaller motors through tendons:
# robomaze keeps the same 12 N m for them (no per-joint figure is published), so a
# sagging wrist is limited by its gains, not by this bound.
ARM_TORQUE_LIMIT = 12.0
ARM_TORQUE_SOURCE = "robotology/community#186 (arms-max-torque: 12 N m)"


def share_dir() -> str:
    """The ``share/iCub`` folder of the installed icub-models package."""
    import icub_models

    urdf = str(icub_models.get_model_file(MODEL_NAME))
    return os.path.dirname(os.path.dirname(os.path.dirname(urdf)))


def urdf_path() -> str:
    import icub_models

    return str(icub_models.get_model_file(MODEL_NAME))


def mesh_dir() -> str:
    return os.path.join(share_dir(), "meshes", "simmechanics")


_PACKAGE_PREFIX = "package://iCub/meshes/simmechanics/"


def load_urdf_spec() -> mujoco.MjSpec:
    """The full URDF as an `MjSpec`, ``package://`` mesh paths resolved into the package."""
    spec = mujoco.MjSpec.from_file(urdf_path())
    meshes = mesh_dir()
    for mesh in spec.meshes:
        if not mesh.file.startswith(_PACKAGE_PREFIX):
            raise ValueError(f"unexpected mesh path {mesh.file!r} in {urdf_path()}")
        mesh.file = os.path.join(meshes, mesh.file[len(_PACKAGE_PREFIX):])
    # Keep every URDF link as a body (the DH frames and the head are looked up by
    # name) and repair the few inertias that violate the triangle inequality.
    spec.compiler.fusestatic = False
    spec.compiler.balanceinertia = True
    # The URDF import dropped its <visual> duplicates already (same meshes as the
    # collision geoms); keep the remaining geoms once their contacts are switched off.
    spec.compiler.discardvisual = False
    return spec


def _is_shell(rgba) -> bool:
    return bool(np.allclose(np.asarray(rgba[:3]), _URDF_SHELL_RGBA, atol=0.02))


def _subtree(body) -> list:
    out, stack = [], [body]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(b.bodies)
    return out


def icub_spec(*, base_pos=(0.0, 0.0, 0.0), gains: dict | None = None,
              gravcomp: bool = True) -> mujoco.MjSpec:
    """The reduced iCub (see the module docstring), ``root_link`` at ``base_pos``."""
    gains = dict(ARM_GAINS if gains is None else gains)
    missing = set(ARM_JOINTS) - set(gains)
    if missing:
        raise ValueError(f"gains lack joint(s) {sorted(missing)}")
    spec = load_urdf_spec()
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for joint in list(spec.joints):
        if joint.name not in ARM_JOINTS:
            spec.delete(joint)
    root = spec.body(ROOT_BODY)
    root.pos = np.asarray(base_pos, dtype=float)
    for name in ARM_JOINTS:
        kp, kv, armature, damping = gains[name]
        joint = spec.joint(name)
        joint.armature = armature
        joint.damping = [damping, 0.0, 0.0]
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=kv)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = np.array(joint.range)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = np.array([-ARM_TORQUE_LIMIT, ARM_TORQUE_LIMIT])
    hand_bodies = set(HAND_GROUP_BODIES)
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
        geom.rgba = SHELL_RGBA if _is_shell(geom.rgba) or geom.parent.name == HEAD_BODY else MECHANICS_RGBA
        geom.group = HAND_GROUP if geom.parent.name in hand_bodies else BODY_GROUP
    if gravcomp:
        for body in _subtree(spec.body(ARM_ROOT_BODY)):
            body.gravcomp = 1.0
    return spec


def arm_qpos_adr(model: mujoco.MjModel) -> np.ndarray:
    """qpos addresses of the seven arm joints, in `ARM_JOINTS` order."""
    return np.array([model.jnt_qposadr[model.joint(n).id] for n in ARM_JOINTS])


def arm_dof_adr(model: mujoco.MjModel) -> np.ndarray:
    return np.array([model.jnt_dofadr[model.joint(n).id] for n in ARM_JOINTS])


def arm_actuators(model: mujoco.MjModel) -> np.ndarray:
    return np.array([model.actuator(n).id for n in ARM_JOINTS])


def joint_limits(model: mujoco.MjModel) -> np.ndarray:
    """(7, 2) joint ranges of the arm, from the URDF."""
    return np.array([model.jnt_range[model.joint(n).id] for n in ARM_JOINTS])
