"""The AX-12 servo model, effect by effect, against hand-computed numbers.

Torque law (robot.actuators): 0 inside the 1-tick margin, the punch just beyond it,
then the measured stiffness, saturating at the stall torque of the supply voltage.
Goal chain (sim.servo): held for a control period, whole ticks, a latency, noise.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from evogait import units
from evogait.gait import MatrixGait
from evogait.robot import pose
from evogait.robot.actuators import ctrl_of
from evogait.robot.build import build_model
from evogait.robot.params import Disturbance, RobotParams, ServoParams
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.sim.servo import GoalSchedule, control_period
from evogait.transfer.playback import DEFAULT_STEP_MS

TICK = units.RAD_PER_TICK  # 0.0051185 rad
# Defaults by hand: 11.1 V of the 12 V rating; slope 32 measured at 17 N m/rad.
STALL = 1.5 * 11.1 / 12  # 1.3875 N m
PUNCH = 32 / 1023 * STALL  # 0.043402 N m
KP = 17.0 * 11.1 / 12  # 15.725 N m/rad


def joint_torque(params: RobotParams, error_rad: float, servo_id: int = 1) -> float:
    """Actuator torque on servo ``servo_id``'s joint at position error goal - q."""
    model = build_model(params)
    data = mujoco.MjData(model)
    spec = params.spec
    q = pose.ready_pose_rad(spec)
    data.qpos[:] = pose.place_on_floor(model, q, spec)
    goal = q.copy()
    goal[spec.index(np.array([servo_id]))[0]] += error_rad
    data.ctrl[:] = ctrl_of(goal)
    mujoco.mj_forward(model, data)
    dof = model.joint(spec.joint_names[spec.index(np.array([servo_id]))[0]]).dofadr[0]
    return float(data.qfrc_actuator[dof])


def test_the_defaults_are_the_hand_computed_numbers():
    sv = ServoParams()
    assert sv.max_torque_nm == pytest.approx(STALL)
    assert sv.punch_nm == pytest.approx(PUNCH)
    assert sv.kp_nm_per_rad == pytest.approx(KP)
    assert sv.margin_rad == pytest.approx(TICK)
    assert sv.control_period_s == DEFAULT_STEP_MS / 1000  # what the hardware plays


@pytest.mark.parametrize(
    "ticks, expected",
    [
        (0.0, 0.0),
        (0.5, 0.0),  # inside the margin: no torque
        (0.99, 0.0),
        (1.5, PUNCH + KP * 0.5 * TICK),  # punch, then the slope beyond the margin
        (5.0, PUNCH + KP * 4 * TICK),
        (15.0, PUNCH + KP * 14 * TICK),  # 1.17 N m, still below stall
        (30.0, STALL),  # saturated
        (-1.5, -(PUNCH + KP * 0.5 * TICK)),
        (-30.0, -STALL),
    ],
)
def test_dead_band_punch_slope_and_saturation(ticks, expected):
    assert joint_torque(RobotParams(), ticks * TICK) == pytest.approx(expected, abs=1e-9)


def test_the_punch_rises_within_a_tenth_of_a_tick():
    torque = joint_torque(RobotParams(), 1.05 * TICK)
    assert 0 < torque < PUNCH  # half-way up the ramp: PUNCH / 2 + KP * 0.05 tick
    assert torque == pytest.approx(PUNCH / 2 + KP * 0.05 * TICK)


def test_voltage_scales_torques_and_speed_but_not_the_back_emf():
    half = RobotParams(servo=ServoParams(supply_voltage_v=6.0))
    assert joint_torque(half, 30 * TICK) == pytest.approx(0.75)  # 1.5 N m * 6 / 12
    assert joint_torque(half, 5 * TICK) == pytest.approx((32 / 1023 * 0.75) + 17.0 * 0.5 * 4 * TICK)
    sv, full = half.servo, ServoParams(supply_voltage_v=12.0)
    assert sv.no_load_speed_at_supply_rad_s == pytest.approx(59 * 2 * np.pi / 60 / 2)
    assert sv.damping_nms_per_rad == full.damping_nms_per_rad == pytest.approx(1.5 / 6.17847)
    assert build_model(half).dof_damping[6] == build_model(RobotParams()).dof_damping[6]


def test_a_margin_of_zero_and_no_punch_is_a_plain_clamped_spring():
    sv = ServoParams(compliance_margin=0, punch=0)
    for ticks in (0.5, 3.0):
        assert joint_torque(RobotParams(servo=sv), ticks * TICK) == pytest.approx(KP * ticks * TICK)


def test_per_servo_slopes_set_each_joints_stiffness():
    sv = ServoParams(joint_slopes=((1, 128), (2, 8)), compliance_margin=0, punch=0)
    p = RobotParams(servo=sv)
    assert joint_torque(p, 3 * TICK, 1) == pytest.approx(4.43 * 11.1 / 12 * 3 * TICK)
    assert joint_torque(p, 3 * TICK, 2) == pytest.approx(51.0 * 11.1 / 12 * 3 * TICK)
    assert joint_torque(p, 3 * TICK, 3) == pytest.approx(KP * 3 * TICK)
    with pytest.raises(ValueError, match="compliance slope must be one of"):
        ServoParams(joint_slopes=((1, 33),))


def _ramp(period_s: float = 1.2) -> MatrixGait:
    """Servo 1 from 412 to 612 ticks and back over a cycle (linear in between)."""
    return MatrixGait(
        table=np.array([[412.0, 612.0]]), motor_ids=(1,), units="ax12", period_s=period_s
    )


def _schedule(gait, **servo) -> GoalSchedule:
    base = dict(control_period_s=0.0, latency_s=0.0, quantise_goals=False)
    return GoalSchedule(gait, RobotParams(servo=ServoParams(**{**base, **servo})), -1.0, 6.0)


def test_goals_are_whole_ticks():
    gait = _ramp()
    t = np.linspace(0, 1.2, 97)
    raw = _schedule(gait).goals(t)[:, 0]
    whole = _schedule(gait, quantise_goals=True).goals(t)[:, 0]
    ticks = units.rad_to_ticks(raw, np.array([1]))
    np.testing.assert_allclose(whole, units.ticks_to_rad(np.round(ticks), np.array([1])))
    assert np.abs(whole - raw).max() <= TICK / 2 + 1e-12
    assert not np.allclose(ticks, np.round(ticks))  # the ramp itself is not whole ticks


def test_goals_are_held_for_a_control_period_aligned_to_the_cycle():
    gait = _ramp(1.2)  # 1.2 s = 50 steps of exactly 24 ms
    assert control_period(1.2, 0.024) == pytest.approx(0.024)
    assert control_period(1.0, 0.024) == pytest.approx(1.0 / 42)  # 41.7 -> 42 steps
    held = _schedule(gait, control_period_s=0.024)
    t = np.array([0.0, 0.0239, 0.024, 0.047, 0.048])
    expected = gait.joint_targets(np.array([0.0, 0.0, 0.024, 0.024, 0.048]))
    np.testing.assert_allclose(held.goals(t), expected)


def test_latency_delays_the_goals():
    gait = _ramp()
    late = _schedule(gait, latency_s=0.05)
    t = np.array([0.0, 0.05, 0.3])
    np.testing.assert_allclose(late.goals(t), gait.joint_targets(np.array([0.0, 0.0, 0.25])))


def _arm_response(latency_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Time and angle of servo 1 (right shoulder) on the standing robot, every 2.5 ms."""
    servo = ServoParams(latency_s=latency_s, control_period_s=0.0)
    sc = Scenario(
        robot=RobotParams(mass_kg=1.7, servo=servo), num_cycles=1, record_dt=0.0025, settle_s=0.5
    )
    with Simulator(num_threads=1) as sim:
        (traj,) = sim.run([_ramp(1.0)], sc)
    return traj.time_s, traj.qpos[:, 0]


def test_latency_is_a_measured_delay_of_the_joint_response():
    t, now = _arm_response(0.0)
    _, late = _arm_response(0.04)  # 16 physics steps
    lo, hi = now[0], now.max()

    def crossing(q: np.ndarray, frac: float) -> float:
        return float(t[np.argmax(q > lo + frac * (hi - lo))])

    for frac in (0.1, 0.5, 0.9):
        assert crossing(late, frac) - crossing(now, frac) == pytest.approx(0.04, abs=0.0026)


def test_goal_noise_is_deterministic_per_seed_and_has_its_spread():
    gait = _ramp()
    t = np.arange(0, 4.8, 0.024)

    def noisy(seed: int) -> np.ndarray:
        p = RobotParams(
            servo=ServoParams(latency_s=0.0, quantise_goals=False),
            disturbance=Disturbance(goal_noise_rad=0.01, seed=seed),
        )
        return GoalSchedule(gait, p, -1.0, 4.8).goals(t)

    clean = _schedule(gait, control_period_s=0.024).goals(t)
    a, b, c = noisy(3), noisy(3), noisy(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    dev = (a - clean).ravel()
    assert dev.std() == pytest.approx(0.01, rel=0.1) and abs(dev.mean()) < 0.002


def test_initial_pose_noise_is_bounded_and_shared_by_a_batch():
    from evogait.sim.rollout import initial_states

    p = RobotParams(disturbance=Disturbance(init_pose_noise_rad=0.02, seed=7))
    model = build_model(p)
    a = initial_states(model, [_ramp(), _ramp()], p.spec, p)
    clean = initial_states(model, [_ramp()], p.spec, RobotParams())
    qidx = 1 + pose.qpos_index(model, p.spec)
    diff = a[0, qidx] - clean[0, qidx]
    assert 0 < np.abs(diff).max() <= 0.02
    np.testing.assert_array_equal(a[0], a[1])


def test_torso_com_offset_and_floor_tilt():
    shift = (0.01, -0.004, 0.0)
    a, b = build_model(RobotParams()), build_model(RobotParams(torso_com_offset_m=shift))
    torso = RobotParams().spec.torso_body
    np.testing.assert_allclose(b.body(torso).ipos - a.body(torso).ipos, shift, atol=1e-12)
    tilted = build_model(RobotParams(floor_tilt_rad=(0.0, 0.05)))
    np.testing.assert_allclose(
        tilted.opt.gravity, [9.81 * np.sin(0.05), 0.0, -9.81 * np.cos(0.05)], atol=1e-9
    )
    assert np.linalg.norm(build_model(RobotParams(floor_tilt_rad=(0.03, 0.05))).opt.gravity) == (
        pytest.approx(9.81)
    )


def test_a_gaits_own_compliance_reaches_the_simulated_robot():
    from evogait.sim.rollout import _robot_for

    gait = replace(_ramp(), compliance={1: 128, 9: 64})
    p = _robot_for(gait, RobotParams())
    assert p.servo.slope_of(1) == 128 and p.servo.slope_of(9) == 64 and p.servo.slope_of(2) == 32
    with Simulator(num_threads=1) as sim:
        soft, stiff = sim.run([gait, _ramp()], Scenario(num_cycles=1))
    assert not np.array_equal(soft.qpos[:, 0], stiff.qpos[:, 0])  # servo 1 is softer


def test_backlash_is_free_play_of_half_the_backlash_either_way():
    b = 0.01
    p = RobotParams(servo=ServoParams(backlash_rad=b))
    model = build_model(p)
    data = mujoco.MjData(model)
    spec = p.spec
    name = spec.joint_names[0]
    play = model.joint(name + "_backlash")
    q = pose.ready_pose_rad(spec)
    for frac, engaged in ((0.0, False), (0.8, False), (-0.8, False), (1.2, True), (-1.2, True)):
        data.qpos[:] = pose.place_on_floor(model, q, spec)
        data.qpos[play.qposadr[0]] = frac * b / 2
        data.ctrl[:] = ctrl_of(q)
        mujoco.mj_forward(model, data)
        limits = [
            i
            for i in range(data.nefc)
            if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT
            and data.efc_id[i] == play.id
        ]
        assert bool(limits) == engaged, frac
        # The servo acts on its gear; nothing drives the link side inside the gap.
        assert data.qfrc_actuator[play.dofadr[0]] == 0.0
    assert model.nv == build_model(RobotParams()).nv + spec.num_servos
