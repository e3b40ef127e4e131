"""The second robot, bioloid-a-long: compiles, actuator order, mass, geometry, stands 2 s."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from evogait.gait import original_gait
from evogait.robot import get_robot, pose
from evogait.robot.actuators import ACTUATORS_PER_SERVO, ctrl_of
from evogait.robot.bioloid_a.params import ARM_LINK_MASSES, LEG_LINK_MASSES, TORSO_MASS_KG
from evogait.robot.bioloid_a_long import PHYSICAL_MASS_KG
from evogait.robot.build import build_xml
from evogait.robot.params import RobotParams, preset
from evogait.sim.rollout import simulate
from evogait.sim.scenario import Scenario

LONG = get_robot("bioloid-a-long")
TYPE_A = get_robot("bioloid-a")


def _model(mass_kg: float = 1.7) -> mujoco.MjModel:
    return LONG.build(RobotParams(mass_kg=mass_kg))


def test_compiles_and_steps_without_nan():
    model = _model()
    data = mujoco.MjData(model)
    data.qpos[:] = pose.place_on_floor(model, pose.ready_pose_rad(LONG))
    data.ctrl[:] = ctrl_of(pose.ready_pose_rad(LONG))
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    assert model.nu == 18 * ACTUATORS_PER_SERVO and model.nq == 7 + 18
    assert 'model="bioloid_type_a_long"' in build_xml(RobotParams(name="bioloid-a-long"))


def test_actuators_in_robotis_id_order_and_shares_the_type_a_servos():
    model = _model()
    for i, name in enumerate(LONG.joint_names):
        assert model.actuator(i).name == name
        assert model.joint(int(model.actuator(i).trnid[0])).name == name
    assert LONG.servo_ids == tuple(range(1, 19)) and LONG.shares_servos(TYPE_A)
    np.testing.assert_array_equal(model.actuator_ctrlrange, TYPE_A.build().actuator_ctrlrange)


@pytest.mark.parametrize("mass", [0.58, 1.0, 1.7, 2.5])
def test_total_mass_matches_request_with_its_own_distribution(mass):
    model = _model(mass)
    assert model.body_subtreemass[1] == pytest.approx(mass, rel=1e-9)
    # Heavier, longer thigh and shin frames than the Type A's, the rest alike.
    ref = _model(PHYSICAL_MASS_KG)
    np.testing.assert_allclose(model.body_mass[1:] / mass, ref.body_mass[1:] / PHYSICAL_MASS_KG)
    assert ref.body("r_thigh").mass[0] == pytest.approx(LEG_LINK_MASSES["thigh"] * 90 / 75)
    assert ref.body("r_hip").mass[0] == pytest.approx(LEG_LINK_MASSES["hip_block"])


def test_physical_mass_is_the_type_a_plus_longer_frames():
    extra = 2 * (LEG_LINK_MASSES["thigh"] * 15 / 75 + (LEG_LINK_MASSES["shin"] - 0.0546) * 14 / 71)
    assert PHYSICAL_MASS_KG == pytest.approx(1.7 + extra) == pytest.approx(1.7212, abs=1e-4)
    assert TORSO_MASS_KG + 2 * sum(ARM_LINK_MASSES.values()) < PHYSICAL_MASS_KG
    assert preset("physical", robot=LONG.name).mass_kg == PHYSICAL_MASS_KG
    assert preset("physical", robot=LONG.name).name == LONG.name


def test_reference_pose_has_longer_straight_legs():
    model = _model()
    data = mujoco.MjData(model)
    data.qpos[:7] = (0, 0, 0, 1, 0, 0, 0)
    data.qpos[pose.qpos_index(model)] = 0.0
    mujoco.mj_kinematics(model, data)
    for side, s in (("r", -1), ("l", 1)):
        np.testing.assert_allclose(data.body(f"{side}_hip").xpos, [0, s * 0.0385, -0.1155])
        # Type A ankle at -0.2615; thigh +15 mm, shin +14 mm.
        np.testing.assert_allclose(data.body(f"{side}_ankle").xpos, [0, s * 0.0385, -0.2905])
    assert pose.p_height_ready_m(model) > pose.p_height_ready_m(TYPE_A.build()) + 0.02


@pytest.mark.parametrize("mass", [0.58, 1.7])
def test_ready_pose_stands_for_two_seconds(mass, assert_stands):
    assert_stands(_model(mass), seconds=2.0)


def test_simulates_the_type_a_gait_on_its_own_model():
    sc_long = Scenario(robot=RobotParams(mass_kg=0.58, name=LONG.name), num_cycles=1)
    sc_a = Scenario(robot=RobotParams(mass_kg=0.58), num_cycles=1)
    (long,) = simulate([original_gait()], sc_long, num_threads=1)
    (a,) = simulate([original_gait()], sc_a, num_threads=1)
    assert long.num_samples == a.num_samples and not long.unstable
    np.testing.assert_array_equal(long.target, a.target)  # same servos, same commands
    assert long.p_pos[0, 2] > a.p_pos[0, 2] + 0.02  # standing taller
