"""The variant sampler: deterministic per (seed, stage, generation, trial), exact at zero width."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evogait.robot.build import build_model
from evogait.robot.params import RobotParams, preset
from evogait.robust import PARAMETERS, RandomiseConfig, RangesError, apply, draws, variants
from evogait.units import RAD_PER_TICK


def test_same_key_same_variants_and_trial_t_independent_of_k():
    base = preset("physical")
    a = variants((3, 1, 7), 8, RandomiseConfig(), base)
    assert a == variants((3, 1, 7), 8, RandomiseConfig(), base)
    assert variants((3, 1, 7), 3, RandomiseConfig(), base) == a[:3]
    assert variants((3, 1, 8), 8, RandomiseConfig(), base) != a
    assert len(set(a)) == 8  # continuous draws: every variant its own robot


def test_trial_draws_only_from_its_own_generator():
    ranges = RandomiseConfig()
    rng = np.random.default_rng([5, 0, 2, 4])
    expected = [float(rng.uniform(0.9, 1.1)), float(rng.uniform(0.5, 1.1))]
    got = draws((5, 0, 2), 5, ranges)[4]
    assert [got["mass_scale"], got["floor_friction"]] == expected
    # The noise seed is drawn after the goal noise, where it was before backlash joined.
    order = list(PARAMETERS)
    order.insert(order.index("goal_noise_rad") + 1, "noise_seed")
    assert list(got) == order


def test_narrowing_one_range_leaves_the_other_draws():
    wide = draws((0, 0, 0), 4, RandomiseConfig())
    fixed = draws((0, 0, 0), 4, RandomiseConfig(mass_scale=(1.0, 1.0)))
    for w, f in zip(wide, fixed, strict=True):
        assert f["mass_scale"] == 1.0
        assert {k: v for k, v in w.items() if k != "mass_scale"} == {
            k: v for k, v in f.items() if k != "mass_scale"
        }


def test_draws_fall_in_their_ranges():
    ranges = RandomiseConfig()
    for v in draws((1, 0, 0), 200, ranges):
        for name in PARAMETERS:
            spec = getattr(ranges, name)
            if name == "compliance_slope":
                assert v[name] in spec
            else:
                assert spec[0] <= v[name] <= spec[1]


def test_zero_width_ranges_give_the_base_robot_exactly(zero_ranges):
    base = RobotParams()
    assert variants((0, 0, 0), 3, zero_ranges, base) == [base] * 3


def test_apply_changes_the_model():
    base = preset("physical")
    p = apply(
        base,
        {
            "mass_scale": 1.1,
            "floor_friction": 0.5,
            "stall_torque_scale": 0.75,
            "compliance_slope": 64,
            "armature_scale": 2.0,
            "gear_friction_scale": 0.5,
        },
    )
    assert p.mass_kg == pytest.approx(1.87) and p.floor_friction == 0.5
    servo = replace(
        base.servo,
        stall_torque_nm=1.125,
        compliance_slope=64,
        armature_kgm2=0.01,
        frictionloss_nm=0.01,
    )
    assert p.servo == servo
    m = build_model(p)
    assert m.body_subtreemass[1] == pytest.approx(1.87)
    assert m.dof_armature[-1] == pytest.approx(0.01)
    # 1.125 N m at 12 V is 1.0406 N m at 11.1 V; the main actuator's clamp leaves room for
    # the punch and the margin (robot.actuators): S - P + kp * d.
    s, p32 = 1.125 * 11.1 / 12, 32 / 1023 * 1.125 * 11.1 / 12
    kp = 9.27 * 0.75 * 11.1 / 12  # measured at slope 64, weaker unit, 11.1 V
    assert p.servo.max_torque_nm == pytest.approx(s)
    assert m.actuator_forcerange[0, 1] == pytest.approx(s - p32 + kp * RAD_PER_TICK)


def test_a_mass_out_of_bounds_is_one_line():
    with pytest.raises(RangesError, match="mass_scale 4 of 3 kg: a robot's total mass"):
        apply(RobotParams(mass_kg=3.0), {"mass_scale": 4.0})


def test_apply_sets_voltage_stiffness_latency_com_tilt_and_noise():
    base = RobotParams()
    values = {
        "supply_voltage_v": 12.6,
        "stiffness_scale": 0.8,
        "latency_s": 0.03,
        "torso_com_x_m": 0.004,
        "torso_com_y_m": -0.002,
        "floor_pitch_rad": 0.01,
        "floor_roll_rad": -0.005,
        "init_pose_noise_rad": 0.003,
        "goal_noise_rad": 0.002,
        "noise_seed": 99,
    }
    p = apply(base, values)
    assert (p.servo.supply_voltage_v, p.servo.stiffness_scale, p.servo.latency_s) == (
        12.6,
        0.8,
        0.03,
    )
    assert p.servo.kp_nm_per_rad == pytest.approx(17.0 * 0.8 * 12.6 / 12)
    assert p.torso_com_offset_m == (0.004, -0.002, 0.0)
    assert p.floor_tilt_rad == (-0.005, 0.01)
    assert (p.disturbance.init_pose_noise_rad, p.disturbance.goal_noise_rad) == (0.003, 0.002)
    assert p.disturbance.seed == 99
    # Without noise the seed is irrelevant and not kept: the variant is the base robot.
    assert apply(base, {"noise_seed": 5}) == base


def test_a_range_added_later_leaves_the_earlier_draws_alone():
    # backlash_rad joined after the others: every other value, the noise seed included,
    # is what it was before (the first 15 parameters and the seed, drawn in that order).
    ranges = RandomiseConfig()
    rng = np.random.default_rng([2, 1, 3, 0])
    before = [rng.uniform(*getattr(ranges, n)) if n != "compliance_slope" else
              rng.integers(3) for n in PARAMETERS[:-1]]  # fmt: skip
    seed = int(rng.integers(2**31))
    got = draws((2, 1, 3), 1, ranges)[0]
    assert got["noise_seed"] == seed and got["mass_scale"] == before[0]
    assert got["goal_noise_rad"] == before[PARAMETERS.index("goal_noise_rad")]
    assert got["backlash_rad"] == 0.0


def test_backlash_gives_each_servo_a_free_play_hinge():
    p = apply(RobotParams(), {"backlash_rad": 0.01})
    m = build_model(p)
    assert p.servo.backlash_rad == 0.01 and m.nv == build_model(RobotParams()).nv + 18
    j = (
        m.joint("r_shoulder_pitch_backlash")
        if "r_shoulder_pitch" in p.spec.joint_names
        else (m.joint(p.spec.joint_names[0] + "_backlash"))
    )
    np.testing.assert_allclose(m.jnt_range[j.id], [-0.005, 0.005])


def test_scales_multiply_the_base_robots_own_values():
    from evogait.robot.params import FORMULA_SERVO

    base = RobotParams(servo=FORMULA_SERVO)
    p = apply(base, {"stiffness_scale": 0.8, "stall_torque_scale": 0.5})
    assert p.servo.stiffness_scale == pytest.approx(FORMULA_SERVO.stiffness_scale * 0.8)
    assert p.servo.kp_nm_per_rad == pytest.approx(1.5 / (32 * RAD_PER_TICK) * 0.8 * 0.5)
