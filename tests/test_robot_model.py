"""The reduced iCub in MuJoCo: structure, pinned gains, colours, a noisy second without warnings."""

import colorsys

import mujoco
import numpy as np
import pytest

from robomaze.robot import model as rm


@pytest.fixture(scope="module")
def mj():
    m = rm.icub_spec(base_pos=(0.0, 0.0, 0.6)).compile()
    return m


def test_only_the_seven_arm_joints_move(mj):
    assert mj.njnt == 7 and mj.nu == 7
    assert [mj.joint(i).name for i in range(mj.njnt)] == list(rm.ARM_JOINTS)
    assert [mj.actuator(i).name for i in range(mj.nu)] == list(rm.ARM_JOINTS)
    # base and torso are welded to the world: the root does not move under gravity
    d = mujoco.MjData(mj)
    mujoco.mj_step(mj, d, 200)
    np.testing.assert_allclose(d.body(rm.ROOT_BODY).xpos, [0, 0, 0.6], atol=1e-12)


def test_gains_are_the_pinned_ones(mj):
    for name, (kp, kv, armature, damping) in rm.ARM_GAINS.items():
        a, j = mj.actuator(name), mj.joint(name)
        assert a.gainprm[0] == pytest.approx(kp)
        assert a.biasprm[1] == pytest.approx(-kp) and a.biasprm[2] == pytest.approx(-kv)
        assert mj.dof_armature[j.dofadr[0]] == pytest.approx(armature)
        assert mj.dof_damping[j.dofadr[0]] == pytest.approx(damping)
        np.testing.assert_allclose(a.ctrlrange, j.range)  # targets cannot leave the URDF limits


def test_step_response_is_fast_and_overdamped(mj):
    d = mujoco.MjData(mj)
    qa, act = rm.arm_qpos_adr(mj), rm.arm_actuators(mj)
    home = np.array([-0.5, 0.4, 0.0, 1.2, 0.0, 0.0, 0.0])
    d.qpos[qa] = home
    d.ctrl[act] = home + 0.2
    traj = []
    for _ in range(250):  # 0.5 s
        mujoco.mj_step(mj, d)
        traj.append(d.qpos[qa] - home)
    traj = np.array(traj)
    assert np.all(traj.max(axis=0) < 0.2 * 1.02)  # no overshoot beyond 2 %
    assert np.all(np.abs(traj[-1] - 0.2) < 0.2 * 0.03)  # within 3 % after 0.5 s, gravity compensated


def test_noisy_control_one_second_no_warnings(mj):
    """The menagerie check: 1 s of noisy targets, no MuJoCo warning, no contact, limits respected."""
    d = mujoco.MjData(mj)
    qa, act = rm.arm_qpos_adr(mj), rm.arm_actuators(mj)
    lim = rm.joint_limits(mj)
    rng = np.random.default_rng(0)
    mid = lim.mean(axis=1)
    d.qpos[qa] = mid
    for _ in range(int(1.0 / mj.opt.timestep)):
        d.ctrl[act] = np.clip(mid + 0.5 * (lim[:, 1] - lim[:, 0]) * rng.uniform(-1, 1, 7), lim[:, 0], lim[:, 1])
        mujoco.mj_step(mj, d)
        assert d.ncon == 0
    assert int(d.warning.number.sum()) == 0
    assert np.all(np.isfinite(d.qpos)) and np.all(np.abs(d.qvel) < 50)
    assert np.all(d.qpos[qa] > lim[:, 0] - 0.05) and np.all(d.qpos[qa] < lim[:, 1] + 0.05)


def test_nothing_on_the_robot_is_red(mj):
    """The vision pipeline thresholds red (markers, ball): the shells must not pass for it."""
    assert mj.ngeom > 30
    for i in range(mj.ngeom):
        r, g, b, _ = mj.geom_rgba[i]
        _, s, _ = colorsys.rgb_to_hsv(r, g, b)
        assert s < 0.15, f"geom {i} of body {mj.body(mj.geom_bodyid[i]).name} is coloured {mj.geom_rgba[i]}"
    assert mj.nmat == 0 or all(colorsys.rgb_to_hsv(*mj.mat_rgba[i][:3])[1] < 0.15 for i in range(mj.nmat))


def test_geom_groups_split_body_and_hand(mj):
    hand = {mj.body(n).id for n in rm.HAND_GROUP_BODIES}
    for i in range(mj.ngeom):
        want = rm.HAND_GROUP if mj.geom_bodyid[i] in hand else rm.BODY_GROUP
        assert mj.geom_group[i] == want
    assert (mj.geom_group == rm.HAND_GROUP).sum() >= 3


def test_meshes_come_from_the_installed_package():
    spec = rm.load_urdf_spec()
    assert len(spec.meshes) > 30
    assert all(m.file.startswith(rm.mesh_dir()) for m in spec.meshes)


def test_bad_gains_are_refused():
    with pytest.raises(ValueError, match="r_elbow"):
        rm.icub_spec(gains={k: v for k, v in rm.ARM_GAINS.items() if k != "r_elbow"})
