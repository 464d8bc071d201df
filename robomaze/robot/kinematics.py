"""Kinematics of the iCub's right arm with Pinocchio, on the same URDF MuJoCo loads.

The full URDF is reduced exactly as `robomaze.robot.model` reduces it in MuJoCo:
every joint but the seven of `ARM_JOINTS` is locked at zero (base and torso fixed).
Poses are expressed in MuJoCo's world frame, i.e. the URDF ``root_link`` frame
shifted by ``base_pos``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import ARM_JOINTS, HAND_FRAME, ROOT_BODY, urdf_path


@dataclass
class IKResult:
    q: np.ndarray
    success: bool
    iterations: int
    position_error: float  # [m]
    rotation_error: float  # [rad]


class ArmKinematics:
    """FK, Jacobians and damped-least-squares IK of the right arm (7 joints)."""

    def __init__(self, base_pos=(0.0, 0.0, 0.0)):
        full = pin.buildModelFromUrdf(urdf_path())
        lock = [full.getJointId(n) for n in full.names[1:] if n not in ARM_JOINTS]
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full))
        names = list(self.model.names[1:])
        if names != list(ARM_JOINTS):
            raise RuntimeError(f"reduced model joints {names} differ from {ARM_JOINTS}")
        self.data = self.model.createData()
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        root = self.model.getFrameId(ROOT_BODY)
        pin.framesForwardKinematics(self.model, self.data, pin.neutral(self.model))
        # world <- root_link: the base offset (root_link is the URDF's world here).
        self.world_from_universe = pin.SE3(np.eye(3), np.asarray(base_pos, dtype=float)) * \
            self.data.oMf[root].inverse()

    # ------------------------------------------------------------ frames
    def frame_id(self, name: str) -> int:
        fid = self.model.getFrameId(name)
        if fid >= self.model.nframes:
            raise ValueError(f"no frame {name!r} in the reduced iCub model")
        return fid

    def add_frame(self, name: str, parent: str, placement: pin.SE3) -> int:
        """An operational frame fixed to frame ``parent`` (e.g. the board's centre in the hand)."""
        pf = self.frame_id(parent)
        parent_frame = self.model.frames[pf]
        fid = self.model.addFrame(pin.Frame(name, parent_frame.parentJoint, pf,
                                            parent_frame.placement * placement, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        return fid

    def fk(self, q, frame: str = HAND_FRAME) -> pin.SE3:
        """World pose of ``frame`` at joint angles ``q``."""
        q = self._check(q)
        pin.forwardKinematics(self.model, self.data, q)
        return self.world_from_universe * pin.updateFramePlacement(self.model, self.data, self.frame_id(frame))

    def jacobian(self, q, frame: str = HAND_FRAME) -> np.ndarray:
        """6x7 geometric Jacobian of ``frame`` (linear; angular), in world-aligned axes at the frame's origin."""
        q = self._check(q)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id(frame), pin.LOCAL_WORLD_ALIGNED)
        R = self.world_from_universe.rotation
        return np.vstack([R @ J[:3], R @ J[3:]])

    def within_limits(self, q, margin: float = 0.0) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower + margin) and np.all(q <= self.upper - margin))

    # ------------------------------------------------------------ IK
    def ik(self, target: pin.SE3, q0, frame: str = HAND_FRAME, *, damping: float = 1e-3,
           max_iter: int = 300, tol_pos: float = 1e-6, tol_rot: float = 1e-6, margin: float = 0.0,
           rest=None, rest_gain: float = 0.0) -> IKResult:
        """Damped least squares on the 6-D pose error, projected into the joint limits
        (shrunk by ``margin``). ``rest``/``rest_gain`` pull the redundant DoF towards a
        posture in the Jacobian's null space."""
        fid = self.frame_id(frame)
        lo, hi = self.lower + margin, self.upper - margin
        if np.any(lo > hi):
            raise ValueError(f"margin {margin} leaves no room inside the joint limits")
        q = np.clip(self._check(q0), lo, hi)
        target_u = self.world_from_universe.inverse() * target
        rest = None if rest is None else self._check(rest)
        eye6 = np.eye(6)
        it = 0
        for it in range(1, max_iter + 1):
            pin.forwardKinematics(self.model, self.data, q)
            cur = pin.updateFramePlacement(self.model, self.data, fid)
            err = pin.log6(cur.actInv(target_u)).vector  # in the frame's own axes
            if np.linalg.norm(err[:3]) < tol_pos and np.linalg.norm(err[3:]) < tol_rot:
                break
            J = pin.computeFrameJacobian(self.model, self.data, q, fid, pin.LOCAL)
            JJt = J @ J.T + damping ** 2 * eye6
            dq = J.T @ np.linalg.solve(JJt, err)
            if rest is not None and rest_gain > 0.0:
                N = np.eye(self.model.nv) - J.T @ np.linalg.solve(JJt, J)
                dq += N @ (rest_gain * (rest - q))
            q = np.clip(q + dq, lo, hi)
        pin.forwardKinematics(self.model, self.data, q)
        cur = pin.updateFramePlacement(self.model, self.data, fid)
        err = pin.log6(cur.actInv(target_u)).vector
        pe, re = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        return IKResult(q=q, success=bool(pe < max(tol_pos, 1e-5) and re < max(tol_rot, 1e-4)),
                        iterations=it, position_error=pe, rotation_error=re)

    def _check(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (self.model.nq,):
            raise ValueError(f"expected {self.model.nq} arm joint angles, got shape {q.shape}")
        return q
