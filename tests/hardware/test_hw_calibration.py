"""Calibration (angle mapping, limits, file) and the playback plan."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evogait.gait import MatrixGait
from evogait.outputs import OutputExistsError
from evogait.robot.bioloid_a.constants import ZERO_TICKS
from evogait.transfer.calibration import (
    DEFAULT_SPEED_CAP,
    Calibration,
    calibration_from_reference_pose,
    default_limits,
    load_calibration,
    save_calibration,
)
from evogait.transfer.errors import CalibrationError, HardwareError, LimitError
from evogait.transfer.playback import (
    make_plan,
    ramp_duration_ms,
    ramp_speeds,
    speed_shortfall,
    step_delays_ms,
)
from evogait.units import RAD_PER_TICK, rad_to_ticks


def test_default_calibration_is_the_simulator_mapping():
    cal = Calibration()
    rad = np.linspace(-0.5, 0.5, 18)
    assert np.allclose(cal.to_ticks(rad), rad_to_ticks(rad))
    assert np.allclose(cal.to_rad(cal.to_ticks(rad)), rad)
    assert cal.to_ticks(np.zeros(18)).tolist() == list(ZERO_TICKS)


def test_default_limits_widen_the_motion_envelope_within_the_servo_range():
    limits = default_limits()
    assert limits[0] == (0, 853)  # 0..833 + 20, low end cut at 0
    assert limits[13] == (479, 1023)  # 499..1015, high end cut at 1023
    assert limits[12] == (8, 544)
    assert all(0 <= lo < hi <= 1023 for lo, hi in limits)


def test_calibration_file_sets_sign_offset_and_limits_per_id(tmp_path):
    path = tmp_path / "cal.json"
    path.write_text(
        json.dumps(
            {
                "format": "evogait-calibration",
                "speed_cap": 200,
                "servos": {"13": {"sign": -1, "offset": 520, "min": 100, "max": 900}},
            }
        )
    )
    cal = load_calibration(path)
    assert cal.speed_cap == 200 and cal.ramp_speed == 60
    rad = np.zeros(18)
    rad[12] = 10 * RAD_PER_TICK
    ticks = cal.to_ticks(rad)
    assert ticks[12] == pytest.approx(510.0)  # 520 - 10: sign -1
    assert ticks[13] == pytest.approx(512.0)  # other IDs keep the defaults
    assert cal.limits_of(13) == (100, 900)
    # the written file loads back to the same calibration
    save_calibration(cal, tmp_path / "copy.json")
    assert load_calibration(tmp_path / "copy.json") == cal
    with pytest.raises(OutputExistsError):
        save_calibration(cal, tmp_path / "copy.json")


@pytest.mark.parametrize(
    ("document", "needle"),
    [
        ({"format": "evogait-calibration", "servos": {"13": {"sign": 2}}}, "servo 13 sign"),
        ({"format": "evogait-calibration", "servos": {"19": {}}}, "not a servo ID"),
        (
            {"format": "evogait-calibration", "servos": {"5": {"max": 1100}}},
            "0 <= min <= max <= 1023",
        ),
        ({"format": "evogait-calibration", "speed_cap": 0}, "speed_cap must be in 1..1023"),
        ({"format": "evogait-calibration", "speed_cap": 50, "ramp_speed": 60}, "ramp_speed"),
        ({"format": "evogait-calibration", "colour": 1}, "unknown key"),
        ({"format": "other"}, "format is"),
    ],
)
def test_bad_calibration_files_fail_with_one_line(tmp_path, document, needle):
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(document))
    with pytest.raises(CalibrationError) as info:
        load_calibration(path)
    message = str(info.value)
    assert needle in message and "\n" not in message and str(path) in message


def test_reference_pose_calibration_moves_offsets_and_limits():
    ticks = np.asarray(ZERO_TICKS) + 3
    cal = calibration_from_reference_pose(ticks)
    assert cal.offset[12] == 515.0
    assert cal.limits_of(13) == (11, 547)
    assert cal.limits_of(1) == (3, 856)


def test_step_delays_add_up_to_the_period():
    delays = step_delays_ms(1.0, 24)
    assert len(delays) == 42 and delays.sum() == 1000 and set(delays) <= {23, 24}
    assert step_delays_ms(0.25, 24).tolist() == [25] * 10


def test_plan_samples_all_18_servos_in_robot_ticks(gait):
    plan = make_plan(gait, Calibration())
    assert plan.ticks.shape == (10, 18) and plan.delays_ms.tolist() == [25] * 10
    expected = np.floor(rad_to_ticks(gait.joint_targets(plan.times_s)) + 0.5)
    assert (plan.ticks == expected).all()
    assert plan.speed == DEFAULT_SPEED_CAP and plan.num_clamped == 0


def test_a_gait_outside_the_limits_is_refused_naming_servo_and_time():
    table = np.full((1, 4), 500.0)
    table[0, 2] = 560.0  # ID 13 max is 544
    gait = MatrixGait(table=table, motor_ids=(13,), period_s=1.0)
    with pytest.raises(LimitError) as info:
        make_plan(gait, Calibration(), step_ms=250)
    message = str(info.value)
    assert "servo 13 (r_knee)" in message and "t = 0.500 s" in message and "step 2 of 4" in message
    assert "`clamp`" in message and "\n" not in message
    plan = make_plan(gait, Calibration(), step_ms=250, clamp=True)
    assert plan.ticks[2, 12] == 544 and plan.num_clamped == 1


def test_speed_must_be_within_1_and_the_cap(gait):
    with pytest.raises(HardwareError, match="at least 1"):
        make_plan(gait, Calibration(), speed=0)
    with pytest.raises(HardwareError, match=f"exceeds the speed cap {DEFAULT_SPEED_CAP}"):
        make_plan(gait, Calibration(), speed=DEFAULT_SPEED_CAP + 1)
    assert make_plan(gait, Calibration(), speed=120).speed == 120


def test_speed_shortfall_names_the_lagging_servo():
    table = np.array([[400.0, 520.0]])  # 120 ticks in 0.1 s needs 1200 ticks/s, about 529 units
    gait = MatrixGait(table=table, motor_ids=(13,), period_s=0.2)
    message = speed_shortfall(make_plan(gait, Calibration(), step_ms=100))
    assert message is not None and "servo 13" in message and "529" in message
    slow = MatrixGait(table=np.array([[500.0, 510.0]]), motor_ids=(13,), period_s=2.0)
    assert speed_shortfall(make_plan(slow, Calibration(), step_ms=1000)) is None


def test_ramp_speeds_make_every_servo_arrive_together():
    present = np.full(18, 512)
    target = present.copy()
    target[0], target[1], target[2] = 612, 462, 513  # distances 100, 50, 1
    speeds = ramp_speeds(present, target, 60)
    assert speeds[:3].tolist() == [60, 30, 1] and speeds[3:].tolist() == [1] * 15
    assert ramp_duration_ms(present, target, 60) == 100 * 1_000_000 // (60 * 2271)
    assert ramp_speeds(present, present, 60).tolist() == [60] * 18
