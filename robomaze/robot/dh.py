"""iKin's standard-DH table of the iCub right arm (``iCubArm`` v2) and its forward kinematics.

Source: robotology icub-main, ``src/libraries/iKin/src/iKinFwd.cpp``,
``iCubArm::allocate`` for version < 3 (REFERENCES.md). Rows 0-2 are the torso
(iKin order pitch, roll, yaw; locked at 0 here, as in iKin's default), rows 3-9
the seven arm joints in `robomaze.robot.model.ARM_JOINTS` order.

Frame conversions to the URDF (checked by tests/test_robot_kinematics.py):

* iKin's root frame is the URDF's ``root_link`` frame (x backwards, y right,
  z up); iKin's base transform ``H0`` maps it to the first DH frame.
* iKin's end-effector frame is the URDF's ``r_hand_dh_frame`` (no extra ``HN``).
* Joint angles: ``q_DH = q_URDF`` for the seven arm joints (same zero, same sign).

The DH table is iCub 2's; ``iCubGazeboV2_7`` is a 2.7 robot, and the chains agree
exactly in orientation but not quite in position (a few millimetres, measured in
the test and in `dh_residual`).
"""

from __future__ import annotations

import math

import numpy as np

D2R = math.pi / 180.0
# (a [m], d [m], alpha [rad], offset [rad], min [deg], max [deg])
IKIN_RIGHT_ARM_V2 = (
    (0.032, 0.0, math.pi / 2, 0.0, -22.0, 84.0),
    (0.0, -0.0055, math.pi / 2, -math.pi / 2, -39.0, 39.0),
    (-0.0233647, -0.1433, math.pi / 2, -105.0 * D2R, -59.0, 59.0),
    (0.0, -0.10774, math.pi / 2, -math.pi / 2, -95.5, 5.0),
    (0.0, 0.0, -math.pi / 2, -math.pi / 2, 0.0, 160.8),
    (-0.015, -0.15228, -math.pi / 2, -105.0 * D2R, -37.0, 100.0),
    (0.015, 0.0, math.pi / 2, 0.0, 5.5, 106.0),
    (0.0, -0.1413, math.pi / 2, -math.pi / 2, -50.0, 50.0),
    (0.0, 0.0, math.pi / 2, math.pi / 2, -65.0, 10.0),
    (0.0625, 0.02598, 0.0, math.pi, -25.0, 25.0),
)
H0 = np.array([[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def dh_matrix(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """Standard DH: Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def ikin_fk(q_arm, torso=(0.0, 0.0, 0.0), *, upto: int | None = None) -> np.ndarray:
    """4x4 pose of the hand (or of DH frame ``upto``) in iKin's root frame."""
    q = np.concatenate([np.asarray(torso, dtype=float), np.asarray(q_arm, dtype=float)])
    if q.shape != (10,):
        raise ValueError(f"expected 7 arm and 3 torso angles, got {q.shape[0] - 3} arm angles")
    H = H0.copy()
    n = len(IKIN_RIGHT_ARM_V2) if upto is None else int(upto)
    for (a, d, alpha, offset, _, _), qi in list(zip(IKIN_RIGHT_ARM_V2, q))[:n]:
        H = H @ dh_matrix(a, d, alpha, qi + offset)
    return H


def ikin_limits() -> np.ndarray:
    """(7, 2) iKin joint ranges of the arm joints, radians (they differ from the URDF's)."""
    return np.array([[lo * D2R, hi * D2R] for (*_, lo, hi) in IKIN_RIGHT_ARM_V2[3:]])
