"""Robot model: compiles, actuator order, mass scaling, sign conventions, standing."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from evogait import units
from evogait.robot import pose
from evogait.robot.actuators import ACTUATORS_PER_SERVO, ctrl_of
from evogait.robot.bioloid_a import constants as C
from evogait.robot.build import build_model, build_xml
from evogait.robot.params import PRESETS_KG, RobotParams, preset


def test_compiles_and_steps_without_nan():
    model = build_model(RobotParams())
    data = mujoco.MjData(model)
    data.qpos[:] = pose.place_on_floor(model, pose.ready_pose_rad())
    data.ctrl[:] = ctrl_of(pose.ready_pose_rad())
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    assert model.nu == 18 * ACTUATORS_PER_SERVO and model.nq == 7 + 18


def test_actuators_in_robotis_id_order():
    model = build_model(RobotParams())
    for i, name in enumerate(C.JOINT_NAMES):
        act = model.actuator(i)
        assert act.name == name
        assert model.joint(int(act.trnid[0])).name == name
    # qpos follows the kinematic tree, not the ID order: the mapping must say so.
    qidx = pose.qpos_index(model)
    assert sorted(qidx.tolist()) == list(range(7, 25))
    assert qidx.tolist() != list(range(7, 25))


@pytest.mark.parametrize("mass", [0.58, 1.0, 1.3, 1.5, 1.7, 2.5])
def test_total_mass_matches_request(mass):
    model = build_model(RobotParams(mass_kg=mass))
    assert model.body_subtreemass[1] == pytest.approx(mass, rel=0.01)
    # The distribution is scaled, not reshaped: every body keeps its share.
    ref = build_model(RobotParams(mass_kg=1.7))
    np.testing.assert_allclose(model.body_mass[1:] / mass, ref.body_mass[1:] / 1.7, rtol=1e-9)


def test_presets():
    assert preset("vrep").mass_kg == 0.58 and preset("physical").mass_kg == 1.7
    assert set(PRESETS_KG) == {"vrep", "physical"}
    with pytest.raises(ValueError, match="unknown preset"):
        preset("heavy")


def test_xml_uses_radians():
    assert 'angle="radian"' in build_xml(RobotParams())


def _fk(model, ticks: dict[int, float]):
    """Forward kinematics with the torso at the origin and the given servo ticks."""
    data = mujoco.MjData(model)
    t = np.full(18, 512.0)
    t[6], t[7] = 358.0, 666.0
    for sid, v in ticks.items():
        t[sid - 1] = v
    data.qpos[:7] = (0, 0, 0, 1, 0, 0, 0)
    data.qpos[pose.qpos_index(model)] = units.ticks_to_rad(t)
    mujoco.mj_kinematics(model, data)
    return data


def test_reference_pose_has_straight_legs_at_fact_sheet_offsets():
    model = build_model(RobotParams())
    data = _fk(model, {})
    for side, s in (("r", -1), ("l", 1)):
        ankle = data.body(f"{side}_ankle").xpos
        hip = data.body(f"{side}_hip").xpos
        np.testing.assert_allclose(hip, [0, s * 0.0385, -0.1155], atol=1e-9)
        np.testing.assert_allclose(ankle, [0, s * 0.0385, -0.2615], atol=1e-9)


def test_knee_signs_decreasing_13_and_increasing_14_flex():
    # Fact sheet: ready-pose knees 240/783, so 13 decreasing and 14 increasing = flexion,
    # which moves the foot behind the knee.
    model = build_model(RobotParams())
    straight = _fk(model, {})
    bent = _fk(model, {13: 412, 14: 612})
    for side in ("r", "l"):
        assert bent.body(f"{side}_ankle").xpos[0] < straight.body(f"{side}_ankle").xpos[0] - 0.02


def test_hip_roll_rise_sways_pelvis_right():
    # F_S_L raises 9, 10, 17, 18 together to shift the pelvis over the right foot: with
    # the torso fixed, both feet move left (+y).
    model = build_model(RobotParams())
    straight = _fk(model, {})
    sway = _fk(model, {9: 533, 10: 533})
    for side in ("r", "l"):
        assert sway.body(f"{side}_foot").xpos[1] > straight.body(f"{side}_foot").xpos[1] + 0.005


def test_hip_yaw_7_up_8_down_turns_left():
    # LT_M_L: 7 rises while 8 falls -> left turn. Rising values turn about -z, so the
    # right foot's toe swings right; with the feet planted that turns the body left.
    model = build_model(RobotParams())
    d = _fk(model, {7: 358 + 50, 8: 666 - 50})
    r_toe = d.body("r_foot").xmat.reshape(3, 3)[:, 0]
    l_toe = d.body("l_foot").xmat.reshape(3, 3)[:, 0]
    assert r_toe[1] < -0.2 and l_toe[1] > 0.2


def test_ready_pose_stands_for_two_seconds(assert_stands):
    for mass in (0.58, 1.7):
        assert_stands(build_model(RobotParams(mass_kg=mass)), seconds=2.0)


def test_fall_limits_keep_the_thesis_ratios():
    model = build_model(RobotParams())
    z_fall, penalty = pose.fall_limits(model)
    assert z_fall / penalty == pytest.approx(0.25 / 0.35)
    assert penalty == pytest.approx(pose.p_height_ready_m(model))
    assert 0.2 < penalty < 0.35
