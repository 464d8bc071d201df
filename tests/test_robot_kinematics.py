"""Pinocchio vs MuJoCo on the same URDF, Jacobians, DLS IK, and iKin's DH table vs the URDF chain."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from robomaze.robot import model as rm
from robomaze.robot.dh import ikin_fk
from robomaze.robot.kinematics import ArmKinematics

BASE = (0.1, -0.2, 0.6)


@pytest.fixture(scope="module")
def kin():
    return ArmKinematics(BASE)


@pytest.fixture(scope="module")
def mj():
    spec = rm.icub_spec(base_pos=BASE)
    m = spec.compile()
    return m, mujoco.MjData(m)


def _rot_deg(Ra, Rb):
    return float(np.degrees(np.linalg.norm(pin.log3(Ra.T @ Rb))))


def test_pinocchio_and_mujoco_agree_on_the_hand_pose(kin, mj):
    m, d = mj
    qa = rm.arm_qpos_adr(m)
    hid = m.body(rm.HAND_FRAME).id
    rng = np.random.default_rng(7)
    worst_p, worst_r = 0.0, 0.0
    for _ in range(50):
        q = rng.uniform(kin.lower, kin.upper)
        d.qpos[qa] = q
        mujoco.mj_kinematics(m, d)
        T = kin.fk(q)
        worst_p = max(worst_p, float(np.linalg.norm(T.translation - d.xpos[hid])))
        worst_r = max(worst_r, _rot_deg(T.rotation, d.xmat[hid].reshape(3, 3)))
    assert worst_p < 1e-3 and worst_r < 0.5  # the bound; in practice ~1e-9 m
    assert worst_p < 1e-6


def test_jacobian_matches_finite_differences(kin):
    q = np.array([-0.6, 0.5, 0.4, 1.0, 0.3, -0.2, 0.1])
    J = kin.jacobian(q)
    T0 = kin.fk(q)
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        T1 = kin.fk(q + dq)
        v = (T1.translation - T0.translation) / eps
        w = pin.log3(T1.rotation @ T0.rotation.T) / eps
        np.testing.assert_allclose(J[:3, i], v, atol=1e-5)
        np.testing.assert_allclose(J[3:, i], w, atol=1e-5)


def test_ik_reaches_reachable_poses_within_limits(kin):
    rng = np.random.default_rng(3)
    mid = (kin.lower + kin.upper) / 2
    ok = 0
    for _ in range(20):
        q_true = rng.uniform(kin.lower + 0.2, kin.upper - 0.2)
        target = kin.fk(q_true)
        q0 = np.clip(q_true + rng.normal(0, 0.25, 7), kin.lower, kin.upper)
        r = kin.ik(target, q0, margin=0.0)
        assert kin.within_limits(r.q)
        if r.success:
            ok += 1
            T = kin.fk(r.q)
            assert np.linalg.norm(T.translation - target.translation) < 1e-5
            assert _rot_deg(T.rotation, target.rotation) < 1e-2
    assert ok >= 18
    # An unreachable target: IK stays inside the limits and reports failure.
    far = pin.SE3(np.eye(3), np.array(BASE) + [-2.0, 0.0, 0.0])
    r = kin.ik(far, mid, max_iter=100)
    assert not r.success and kin.within_limits(r.q) and r.position_error > 1.0


def test_ikin_dh_table_against_the_urdf_chain(kin):
    """The thesis's check: iKin's DH chain (iCub 2) vs the URDF (iCub 2.7).

    Frame conversions: iKin root = URDF root_link, iKin end effector = URDF
    r_hand_dh_frame, q_DH = q_URDF, torso at 0. Orientation agrees to numerical
    precision; position differs by up to ~10 mm (mean ~7 mm), which two length
    differences explain to within 1.5 mm (robomaze/robot/dh.py, envs/maze/icub.md).
    """
    base = ArmKinematics((0.0, 0.0, 0.0))
    rng = np.random.default_rng(0)
    pos, rot = [], []
    for _ in range(200):
        q = rng.uniform(base.lower, base.upper)
        T = base.fk(q).homogeneous
        H = ikin_fk(q)
        pos.append(np.linalg.norm(T[:3, 3] - H[:3, 3]))
        rot.append(_rot_deg(T[:3, :3], H[:3, :3]))
    pos = np.array(pos)
    assert max(rot) < 1e-3
    assert pos.max() < 0.012 and 0.004 < pos.mean() < 0.009
    # A wrong conversion (e.g. a sign flip of one joint) is far worse than the residual.
    q = np.array([-0.6, 0.5, 0.4, 1.0, 0.3, -0.2, 0.1])
    qf = q.copy()
    qf[2] = -qf[2]
    assert np.linalg.norm(base.fk(q).translation - ikin_fk(qf)[:3, 3]) > 0.03


def test_ik_rejects_bad_input(kin):
    with pytest.raises(ValueError, match="7 arm joint"):
        kin.fk(np.zeros(6))
    with pytest.raises(ValueError, match="no frame"):
        kin.fk(np.zeros(7), frame="nope")
