"""Dead-time compensation: each servo sent earlier by exactly its own extra delay."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evogait import units
from evogait.adapt.deadtime import compensate, equalised, shifts_s, timestamps_for
from evogait.gait import load_gait
from evogait.gait.matrix import MatrixGait
from evogait.robot.params import RobotParams
from evogait.sim.servo import GoalSchedule

LATENCIES = ((9, 0.030), (11, 0.0174), (13, 0.045), (16, 0.020))
"""Hand-set: the quickest servo of the robot is at the common 17.4 ms."""


def robot(latencies=LATENCIES) -> RobotParams:
    p = RobotParams()
    return replace(p, servo=replace(p.servo, joint_latencies_s=tuple(latencies)))


def test_shifts_are_each_servos_delay_beyond_the_quickest():
    gait = load_gait("fast")
    got = shifts_s(gait, robot())
    want = {sid: 0.0 for sid in gait.motor_ids}
    want.update({9: 0.030 - 0.0174, 13: 0.045 - 0.0174, 16: 0.020 - 0.0174})
    assert got.keys() == want.keys()
    for sid, shift in want.items():
        assert got[sid] == pytest.approx(shift, abs=1e-15), sid


def test_a_compensated_column_is_the_source_shifted_by_exactly_its_shift():
    gait = load_gait("fast")
    comp, shifts = compensate(gait, robot())
    assert isinstance(comp, MatrixGait) and comp.num_timestamps == timestamps_for(gait)
    assert comp.period_s == gait.period_s and comp.motor_ids == gait.motor_ids
    # At the compensated table's own columns the values are the source's, shifted.
    phase = np.arange(comp.num_timestamps) / comp.num_timestamps
    for row, sid in enumerate(gait.motor_ids):
        moved = (phase + shifts[sid] / gait.period_s) % 1.0
        assert np.allclose(comp.table[row], gait.values(moved)[row], atol=1e-9), sid
    # Unshifted servos keep their trajectory (to the resampling, exactly at the columns).
    row = gait.motor_ids.index(11)
    assert np.allclose(comp.table[row], gait.values(phase)[row], atol=1e-9)


def test_a_robot_with_one_latency_gets_the_gait_back_unshifted():
    gait = load_gait("fast")
    comp, shifts = compensate(gait, RobotParams())
    assert set(shifts.values()) == {0.0}
    t = np.linspace(0.0, 2 * gait.period_s, 97)
    assert np.allclose(comp.joint_targets(t), gait.joint_targets(t), atol=1e-6)


def test_the_servos_act_on_what_the_equalised_robot_acts_on():
    """Played on the robot, the compensated gait's goals at the servos are the source
    gait's on ``equalised(robot)``: every servo at the quickest latency (goals every
    physics step, not quantised, so the comparison is of the timing alone)."""
    gait = load_gait("fast")
    p = robot()
    p = replace(p, servo=replace(p.servo, control_period_s=0.0, quantise_goals=False))
    comp, _ = compensate(gait, p)
    eq = equalised(p)
    assert {eq.servo.latency_of(i) for i in eq.spec.servo_ids} == {0.0174}
    t = np.arange(0.1, 3.0, p.sim_dt)
    on_robot = GoalSchedule(comp, p, -1.0, 3.0).goals(t)
    on_equal = GoalSchedule(gait, eq, -1.0, 3.0).goals(t)
    # Within a hundredth of a tick: the table's resampling (4 columns per source column).
    assert np.abs(on_robot - on_equal).max() < 0.01 * units.RAD_PER_TICK
    # Without compensation the late servos are off by their delays (the hip roll 9
    # swings 25 ticks a cycle; 12.6 ms late it is ticks away from its goal).
    plain = GoalSchedule(gait, p, -1.0, 3.0).goals(t)
    col = p.spec.index([9])[0]
    assert np.abs(plain[:, col] - on_equal[:, col]).max() > 2 * units.RAD_PER_TICK
