"""Batched rollouts: determinism, early stop at a fall, speed limit, instability flag."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evogait.fitness import FitnessConfig
from evogait.gait import MatrixGait, original_gait
from evogait.metrics import compute_metrics
from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.robot.params import FORMULA_SERVO, RobotParams, ServoParams
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator, simulate
from evogait.sim.scenario import Scenario
from evogait.sim.servo import command_profile


def _fields(t):
    return [
        t.time_s,
        t.p_pos,
        t.torso_quat,
        t.qpos,
        t.qvel,
        t.torque,
        t.target,
        t.foot_force,
        t.zmp,
    ]


def _short(mass=0.58, **kw):
    return Scenario(robot=RobotParams(mass_kg=mass), num_cycles=1, **kw)


def test_command_profile_hand_computed():
    goal = np.array([[[1.0], [1.0], [1.0], [-1.0]]])  # (batch 1, 4 steps, 1 actuator)
    out, last = command_profile(goal, np.zeros((1, 1)), speed_rad_s=0.4, dt=1.0)
    np.testing.assert_allclose(out[0, :, 0], [0.4, 0.8, 1.0, 0.6])
    np.testing.assert_allclose(last, [[0.6]])
    same, _ = command_profile(goal, np.zeros((1, 1)), speed_rad_s=float("inf"), dt=1.0)
    np.testing.assert_array_equal(same, goal)


def test_moving_speed_units():
    assert ServoParams(moving_speed=0).speed_limit_rad_s == float("inf")
    # 0.111 rpm per unit: 300 units = 33.3 rpm = 3.487 rad/s
    assert ServoParams(moving_speed=300).speed_limit_rad_s == pytest.approx(
        300 * 0.111 * 2 * np.pi / 60
    )


def test_trajectory_shapes_and_sampling():
    sc = _short()
    (t,) = simulate([original_gait()], sc, num_threads=1)
    period = original_gait().period_s
    n = int(round(period / sc.record_dt)) + 1
    assert t.num_samples == n
    np.testing.assert_allclose(t.time_s, np.arange(n) * sc.record_dt)
    assert t.qpos.shape == (n, 18) and t.foot_force.shape == (n, 2, 3) and t.zmp.shape == (n, 3)
    # Commanded targets at t = 0 are the gait's first pose.
    np.testing.assert_allclose(t.target[0], original_gait().joint_targets(np.zeros(1))[0])
    # The robot carries its weight on its feet: mean vertical force ~ m g.
    assert np.mean(t.foot_force[:, :, 2].sum(axis=1)) == pytest.approx(0.58 * 9.81, rel=0.05)


def test_bit_identical_across_threads_and_batches():
    g0 = original_gait()
    g1 = original_gait(seconds_per_phase=0.7)
    sc = _short()
    with Simulator(num_threads=1) as s1, Simulator(num_threads=2) as s2:
        a = s1.run([g0, g1, g0], sc)
        b = s2.run([g1, g0], sc)
        c = s1.run([g0], sc)
    for x, y in [(a[0], b[1]), (a[1], b[0]), (a[2], c[0]), (a[0], a[2])]:
        for u, v in zip(_fields(x), _fields(y), strict=True):
            np.testing.assert_array_equal(u, v)


def test_stopping_at_a_fall_does_not_change_metrics():
    # The original gait falls on the 1.7 kg robot with the formula servo in its first cycles.
    sc = Scenario(robot=RobotParams(mass_kg=1.7, servo=FORMULA_SERVO), num_cycles=2)
    z_fall, penalty = pose.fall_limits(build_model(sc.robot))
    (stopped,) = simulate([original_gait()], sc, num_threads=1)
    (full,) = simulate([original_gait()], replace(sc, stop_on_fall=False), num_threads=1)
    ms, mf = compute_metrics(stopped, z_fall, penalty), compute_metrics(full, z_fall, penalty)
    assert ms["fell"] and mf["fell"]
    assert stopped.num_samples < full.num_samples
    ms.pop("sim_time_s"), mf.pop("sim_time_s")
    assert ms == mf


def test_chunk_length_is_invisible_when_nothing_falls():
    sc = _short()
    (a,) = simulate([original_gait()], sc, num_threads=1)
    (b,) = simulate([original_gait()], replace(sc, chunk_s=0.5), num_threads=1)
    # Chunks restart the solver's warm start, so allow round-off, not behaviour changes.
    np.testing.assert_allclose(a.p_pos, b.p_pos, atol=1e-4)


def test_speed_limit_slows_the_joints():
    slow = RobotParams(mass_kg=0.58, servo=ServoParams(moving_speed=50))  # 0.58 rad/s
    gait = MatrixGait(
        table=np.array([[300.0, 700.0]]), motor_ids=(1,), units="ax12", period_s=2.0
    )  # right shoulder pitch swings 400 ticks (2 rad) each second
    (t,) = simulate([gait], Scenario(robot=slow, num_cycles=1, settle_s=0.2), num_threads=1)
    limit = slow.servo.speed_limit_rad_s
    speed = np.abs(t.qvel[:, 0])
    # The joint lags the moving command, catches up (a short overshoot) and then follows it.
    assert speed.max() < 1.5 * limit
    assert np.median(speed[(t.time_s > 0.3) & (t.time_s < 1.0)]) == pytest.approx(limit, rel=0.05)
    (fast,) = simulate(
        [gait], Scenario(robot=RobotParams(mass_kg=0.58), num_cycles=1), num_threads=1
    )
    assert np.abs(fast.qvel[:, 0]).max() > 3 * limit


def test_unstable_physics_is_flagged_not_raised():
    # A 10 g robot with a servo 20x stiffer than the stiffest slope, no armature and a
    # 10 ms step diverges (MuJoCo resets it); the caller gets a flagged, truncated result.
    servo = ServoParams(
        armature_kgm2=0.0, compliance_slope=2, stiffness_scale=20.0, frictionloss_nm=0.0
    )
    robot = RobotParams(mass_kg=0.01, sim_dt=0.01, servo=servo)
    bad = Scenario(robot=robot, num_cycles=1, settle_s=0.01, record_dt=0.01, stop_on_fall=False)
    (t,) = simulate([original_gait()], bad, num_threads=1)
    assert t.unstable and t.error == "unstable physics"
    assert 0 < t.num_samples < 100
    assert np.isfinite(t.p_pos).all() and np.isfinite(t.qvel).all()


def test_original_gait_walks_on_the_light_model():
    sc = Scenario(robot=RobotParams(mass_kg=0.58), num_cycles=5)
    (t,) = simulate([original_gait()], sc)
    z_fall, penalty = pose.fall_limits(build_model(sc.robot))
    m = compute_metrics(t, z_fall, penalty)
    assert not m["fell"] and not m["unstable"]
    assert m["dx_m"] > 0.3


def test_a_robot_thrown_by_its_first_pose_is_flagged_non_physical():
    # A random oscillator gait the benchmark evolved from scratch (fast_scratch, thesis
    # GA, seed 0): its first pose interpenetrates, the contact solver throws the robot
    # 16 m high and 6.5 m forward, and without this check it scored 0.19 m/s.
    from pathlib import Path

    from evogait.gait import load_gait_file
    from evogait.sim.rollout import MAX_HEIGHT_M

    gait = load_gait_file(Path(__file__).parent / "data/thrown.json")
    sc = Scenario(robot=RobotParams(mass_kg=1.7), duration_s=30.0)
    (t,) = simulate([gait], sc, num_threads=1)
    assert t.unstable and t.error.startswith("non-physical motion")
    assert t.num_samples == 0 or (t.p_pos[:, 2] <= MAX_HEIGHT_M).all()
    with Simulator(1) as sim:
        (s,) = simulate_and_score(sim, [gait], sc, FitnessConfig(distance="speed"))
    assert s.fitness == float("-inf") and s.metrics["unstable"]


def test_walks_and_falls_stay_far_inside_the_physical_bounds():
    from evogait.sim.rollout import MAX_HEIGHT_M, MAX_SPEED_M_S

    sc = Scenario(robot=RobotParams(mass_kg=1.7), num_cycles=1, stop_on_fall=False)
    fast = original_gait(seconds_per_phase=0.1)  # 1.4 s cycles: it falls over
    trajs = simulate([original_gait(), fast], sc, num_threads=1)
    for t in trajs:
        assert not t.unstable
        speed = np.linalg.norm(np.diff(t.p_pos, axis=0), axis=1) / sc.record_dt
        assert t.p_pos[:, 2].max() < MAX_HEIGHT_M / 2 and speed.max() < MAX_SPEED_M_S / 2
