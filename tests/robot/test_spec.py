"""Robot specs and their registry: every robot compiles, steps, and matches its spec."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from evogait import units
from evogait.gait import MatrixGait, gait_from_dict, gait_to_dict, original_gait
from evogait.robot import DEFAULT_ROBOT, ROBOTS, get_robot, pose, robot_of_model
from evogait.robot.actuators import ACTUATORS_PER_SERVO, ctrl_of
from evogait.robot.bioloid_a import constants as C
from evogait.robot.params import RobotParams, preset
from evogait.robot.registry import UnknownRobotError
from evogait.robot.spec import RobotSpec
from evogait.robot.summary import format_summary, model_summary


@pytest.mark.parametrize("name", list(ROBOTS))
def test_every_robot_compiles_steps_and_follows_its_spec(name):
    spec = get_robot(name)
    model = spec.build()
    assert robot_of_model(model) is spec
    assert model.nu == spec.num_servos * ACTUATORS_PER_SERVO
    for i, joint in enumerate(spec.joint_names):
        assert model.actuator(i).name == joint
        assert model.joint(int(model.actuator(i).trnid[0])).name == joint
        np.testing.assert_array_equal(model.joint(joint).axis, spec.joint_axes[i])
    for sensor in (spec.tracked_pos_sensor, spec.torso_quat_sensor, spec.ground_contact_sensor):
        model.sensor(sensor)
    data = mujoco.MjData(model)
    ready = pose.ready_pose_rad(spec)
    data.qpos[:] = pose.place_on_floor(model, ready)
    data.ctrl[:] = ctrl_of(ready)
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()


@pytest.mark.parametrize("name", list(ROBOTS))
def test_summary_names_the_robot(name):
    summary = model_summary(get_robot(name).build(RobotParams(mass_kg=0.58)))
    assert summary["robot"] == name
    assert summary["total_mass_kg"] == pytest.approx(0.58)
    assert f"--robot {name}" in format_summary(summary).splitlines()[0]


def test_default_robot_is_the_type_a_of_the_constants():
    spec = get_robot(DEFAULT_ROBOT)
    assert DEFAULT_ROBOT == "bioloid-a" and RobotParams().spec is spec
    assert spec.servo_ids == C.SERVO_IDS and spec.joint_names == C.JOINT_NAMES
    assert spec.ready_pose_ticks == C.READY_POSE_TICKS and spec.gait_ids == C.GAIT_IDS
    assert spec.zero_ticks[6:8] == (358.0, 666.0) and spec.id_text == "1..18"
    assert not hasattr(units, "ZERO_TICKS")  # no module globals of a robot


def test_unknown_robot_is_one_line_naming_the_choices():
    with pytest.raises(UnknownRobotError, match=r"unknown robot 'bioloid-z'; choose one of: "):
        get_robot("bioloid-z")
    with pytest.raises(ValueError, match="choose one of: bioloid-a"):
        RobotParams(name="nope")
    with pytest.raises(ValueError, match="unknown robot"):
        MatrixGait(table=[[512.0]], motor_ids=(9,), robot="nope")
    with pytest.raises(ValueError, match="unknown preset"):
        preset("heavy", robot="bioloid-a")


def test_spec_checks_its_tables():
    spec = get_robot(DEFAULT_ROBOT)
    with pytest.raises(ValueError, match="zero_ticks needs 18 entries"):
        spec.variant(name="broken", zero_ticks=(512.0,))
    with pytest.raises(ValueError, match="servo ID 19 is outside 1..18"):
        spec.index([9, 19])


def _renumbered(spec: RobotSpec) -> RobotSpec:
    """The Type A with its servos on bus IDs 21..38 and the hip yaws centred."""
    return spec.variant(
        name="renumbered",
        model_name="renumbered",
        servo_ids=tuple(range(21, 39)),
        gait_ids=tuple(range(29, 39)),
        zero_ticks=(512.0,) * 18,
    )


def test_units_and_gaits_take_ids_and_zeros_from_the_spec(monkeypatch):
    spec = _renumbered(get_robot(DEFAULT_ROBOT))
    monkeypatch.setitem(ROBOTS, spec.name, spec)
    np.testing.assert_array_equal(units.ticks_to_rad([512.0, 612.0], [27, 21], robot=spec),
                                  [0.0, 100 * units.RAD_PER_TICK])  # fmt: skip
    assert units.ticks_to_rad([358.0], [7])[0] == 0.0  # default robot: ID 7 zero at 358
    gait = MatrixGait(table=[[500.0, 520.0]], motor_ids=(33,), hold={21: 600.0}, robot=spec.name)
    assert MatrixGait(table=[[1.0]] * 10, robot=spec.name, units="rad").motor_ids == spec.gait_ids
    targets = gait.joint_targets(np.array([0.0]))
    assert targets.shape == (1, 18)
    assert targets[0, 12] == pytest.approx((500 - 512) * units.RAD_PER_TICK)  # ID 33
    assert targets[0, 0] == pytest.approx((600 - 512) * units.RAD_PER_TICK)  # ID 21 held
    with pytest.raises(ValueError, match=r"servo ID 13 is outside 21..38"):
        MatrixGait(table=[[500.0]], motor_ids=(13,), robot=spec.name)
    with pytest.raises(ValueError, match=r"servo ID 33 is outside 1..18"):
        MatrixGait(table=[[500.0]], motor_ids=(33,))


def test_gait_files_name_only_a_non_default_robot(monkeypatch):
    document = gait_to_dict(original_gait())
    assert "meta" not in document and original_gait().robot == DEFAULT_ROBOT
    assert gait_from_dict(document) == original_gait()
    copy = get_robot(DEFAULT_ROBOT).variant(name="copy", model_name="copy")
    monkeypatch.setitem(ROBOTS, copy.name, copy)
    other = MatrixGait(table=[[500.0, 520.0]], motor_ids=(9,), robot="copy")
    document = gait_to_dict(other, meta={"note": "x"})
    assert document["meta"] == {"note": "x", "robot": "copy"}
    assert gait_from_dict(document) == other
    assert gait_from_dict(document) != MatrixGait(table=[[500.0, 520.0]], motor_ids=(9,))
    document["meta"]["robot"] = "bioloid-q"
    with pytest.raises(ValueError, match="meta.robot is 'bioloid-q', not a known robot"):
        gait_from_dict(document)


def test_simulator_refuses_a_gait_for_other_servos(monkeypatch):
    from evogait.sim.rollout import simulate
    from evogait.sim.scenario import Scenario

    spec = _renumbered(get_robot(DEFAULT_ROBOT))
    monkeypatch.setitem(ROBOTS, spec.name, spec)
    gait = MatrixGait(table=[[500.0]], motor_ids=(29,), robot=spec.name)
    with pytest.raises(ValueError, match="is for robot renumbered, whose servos differ"):
        simulate([gait], Scenario(num_cycles=1), num_threads=1)
