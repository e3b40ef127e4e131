"""Timelines and transitions (steer/timeline.py, steer/pieces.py): continuity, the speed
cap, the fade arithmetic by hand, and real MuJoCo rollouts that must not fall."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evogait.gait import MatrixGait, load_gait
from evogait.robot import default_robot
from evogait.robot.params import RobotParams
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.steer import ROLES, Timeline, builtin_set, mean_pose, ready_pose, speed_cap_rad_s
from evogait.steer.pieces import PIECES, gait_pieces, sample, set_pieces, to_ticks
from evogait.steer.timeline import (
    MIN_RAMP_S,
    SETTLE_S,
    SPEED_MARGIN,
    fade_speed_excess,
    ramp_duration,
    smoothstep,
)
from evogait.transfer.calibration import DEFAULT_SPEED_CAP, load_calibration

CAP = speed_cap_rad_s(DEFAULT_SPEED_CAP)  # the default speed cap, in rad/s


def test_speed_cap_units():
    # 300 units x 0.111 rpm = 33.3 rpm = 3.487 rad/s (AX-12 moving speed, fact sheet 4).
    assert speed_cap_rad_s(300) == pytest.approx(33.3 * 2 * math.pi / 60, rel=1e-12)


def test_ready_pose_is_page_31():
    spec = default_robot()
    ticks = np.rint(np.degrees(ready_pose(spec)) / (300 / 1023)) + np.asarray(
        [358 if i == 7 else 666 if i == 8 else 512 for i in spec.servo_ids]
    )
    assert ticks.astype(int).tolist() == list(spec.ready_pose_ticks)


def test_smoothstep_by_hand():
    assert smoothstep(np.array([-1.0, 0.0, 0.5, 1.0, 2.0])).tolist() == [0.0, 0.0, 0.5, 1.0, 1.0]
    assert smoothstep(np.array([0.25]))[0] == pytest.approx(3 / 16 - 2 / 64)


def test_ramp_duration_and_profile_by_hand():
    a, b = np.zeros(18), np.zeros(18)
    b[3] = 1.0  # one joint moves 1 rad
    d = ramp_duration(a, b, 2.0)
    assert d == pytest.approx(0.5 * math.pi * 1.0 / (SPEED_MARGIN * 2.0))
    assert ramp_duration(a, a + 1e-4, 2.0) == MIN_RAMP_S
    tl = Timeline(a, 2.0)
    tl.ramp_to(b)
    x = tl.joint_targets([0.0, d / 2, d, d + 5.0])
    assert x[:, 3].tolist() == pytest.approx([0.0, 0.5, 1.0, 1.0])
    assert np.all(x[:, [0, 1, 2, 4]] == 0.0)
    # The cosine's peak speed is pi/2 x travel / d = SPEED_MARGIN x the speed.
    assert tl.peak_speed_rad_s(step_s=1e-4) == pytest.approx(SPEED_MARGIN * 2.0, rel=1e-4)


def test_loop_fade_by_hand():
    # One motor, a triangle around 10 ticks: mean 10, gait(t) - mean = +-2.
    gait = MatrixGait(table=[[8.0, 12.0]], motor_ids=(9,), period_s=1.0, units="ax12")
    mean = mean_pose(gait)
    tl = Timeline(mean, CAP)
    seg = tl.loop(gait, 3)
    col = default_robot().index((9,))[0]
    t = np.array([0.0, 0.5, 1.5, 2.5, 3.0])
    got = tl.joint_targets(t)[:, col]
    own = gait.joint_targets(t)[:, col]
    alpha = np.array(
        [0.0, smoothstep(np.array([0.5]))[0], 1.0, smoothstep(np.array([0.5]))[0], 0.0]
    )
    assert got == pytest.approx(mean[col] + alpha * (own - mean[col]))
    assert seg.start_pose == pytest.approx(mean) and seg.end_pose == pytest.approx(mean)


def test_timeline_is_continuous_and_within_the_cap():
    gaits = builtin_set()
    tl = Timeline(ready_pose(), CAP)
    tl.hold(SETTLE_S)
    for role in ROLES:
        tl.play(gaits[role], 2, label=role)
    tl.play(gaits["forward"], 2, via_ready=True)
    tl.ramp_to(ready_pose())
    tl.hold(SETTLE_S)
    # Every segment starts where the previous ended.
    for prev, seg in zip(tl.segments, tl.segments[1:], strict=False):
        assert np.max(np.abs(seg.start_pose - prev.end_pose)) < 1e-9
    assert tl.peak_speed_rad_s() <= SPEED_MARGIN * CAP + 1e-9
    # No step of the whole timeline (fades included) is faster than the cap or the gaits.
    t = np.arange(0.0, tl.period_s, 0.004)
    v = np.abs(np.diff(tl.joint_targets(t), axis=0)).max() / 0.004
    own = max(np.abs(np.diff(gaits[r].joint_targets(t[:500]), axis=0)).max() / 0.004 for r in ROLES)
    assert v <= max(CAP, own) + 1e-6
    assert tl.joint_targets([-1.0])[0] == pytest.approx(ready_pose())
    assert tl.joint_targets([tl.period_s + 9])[0] == pytest.approx(ready_pose())


@pytest.mark.parametrize("role", ROLES)
def test_fading_is_never_faster_than_the_gait(role):
    assert fade_speed_excess(builtin_set()[role]) <= 1e-9


def test_pieces_join_and_equal_the_timeline():
    gait = builtin_set()["turn-left"]
    p = gait_pieces("turn-left", gait, CAP)
    tl = Timeline(ready_pose(), CAP)
    tl.play(gait, 3)
    tl.ramp_to(ready_pose())
    # entry + fade_in + loop + fade_out + exit, laid end to end, is the timeline.
    t0 = 0.0
    for name in PIECES:
        piece = p.piece(name)
        tau = np.linspace(0.0, piece.duration_s, 7)
        assert piece.targets(tau) == pytest.approx(tl.joint_targets(t0 + tau), abs=1e-12)
        t0 += piece.duration_s
    assert t0 == pytest.approx(tl.period_s)


def test_sample_and_ticks():
    cal = load_calibration(None)
    pieces = set_pieces(builtin_set(), CAP)
    for p in pieces.values():
        for name in PIECES:
            times, x = sample(p.piece(name), 0.024)
            assert times[0] == 0.0 and times[-1] < p.piece(name).duration_s
            step = np.diff(times)
            assert np.allclose(step, step[0]) and abs(step[0] - 0.024) <= 0.012
            ticks = to_ticks(x, cal, times)
            assert ticks.dtype.kind == "i" and ticks.shape == x.shape
    ready = to_ticks(ready_pose()[None, :], cal)[0]
    assert ready.tolist() == list(default_robot().ready_pose_ticks)


def test_loop_refuses_a_jump():
    tl = Timeline(ready_pose(), CAP)
    with pytest.raises(ValueError, match="does not start where"):
        tl.loop(load_gait("fast"), 4)  # not ramped to its mean pose first


def _stands(tls, robot):
    with Simulator(2) as sim:
        out = []
        for tl in tls:
            (traj,) = sim.run([tl], Scenario(robot=robot, duration_s=tl.period_s))
            out.append(traj)
    from evogait.metrics import fell
    from evogait.robot import pose
    from evogait.robot.build import build_model

    z_fall, _ = pose.fall_limits(build_model(robot))
    return [not fell(t, z_fall) and not t.unstable for t in out]


def test_start_loop_end_and_switches_stand_nominal():
    """The chains the issue names, on the nominal 1.7 kg robot (all pairs and every
    role are in benchmarks/transitions.py; here a start-end and four switches)."""
    gaits = builtin_set()
    tls = []
    for a, b in [("forward", "turn-left"), ("turn-right", "backward"), ("side-left", "forward")]:
        tl = Timeline(ready_pose(), CAP)
        tl.hold(SETTLE_S)
        tl.play(gaits[a], 3, label=a)
        tl.play(gaits[b], 3, label=b)
        tl.ramp_to(ready_pose())
        tl.hold(SETTLE_S)
        tls.append(tl)
    assert _stands(tls, RobotParams(mass_kg=1.7)) == [True] * len(tls)
