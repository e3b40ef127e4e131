"""The trials an adaptation meets (evogait.adapt.ranges), checked by hand: the residual
ranges pin every parameter but the floor, battery, start pose and goal noise, so a
variant's servos are the identified robot's exactly; the ranges around it are sqrt(3) x
the RMS of the sds wide and its draws stay within them; a latency or dead band drawn
below 0 is 0."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from evogait.adapt.ranges import (
    RESIDUAL,
    around_identified,
    half_width,
    residual_ranges,
    servo_widths,
)
from evogait.robot.file import parse_robot_file
from evogait.robot.params import Disturbance
from evogait.robust import RangesError, apply, variants
from evogait.robust.config import BOUNDS, FIELD_RANGES, NO_SPREAD, PARAMETERS, parse_ranges

IDS = tuple(range(1, 19))
# Tables in servo-ID order, no neutral entries: what the sampler writes back, exactly.
SERVO = {
    "latency_s": 0.02,
    # 0.0515: where the common latency plus the unit's distance from it is not the unit's
    # latency in floating point (0.02 + (0.0515 - 0.02) != 0.0515): kept exactly.
    "joint_latencies_s": [[3, 0.0515], [9, 0.026], [13, 0.031]],
    "joint_stiffness_scales": [[1, 0.8], [2, 1.25]],
    "joint_margins_ticks": [[1, 0.5], [4, 2.0]],
    "joint_punch_scales": [[3, 0.0], [4, 2.0]],
    "joint_zero_offsets_ticks": [[5, -1.5], [6, 2.0]],
    "stiffness_scale": 0.9,
    "compliance_slope": 64,
    "backlash_rad": 0.004,
}
SDS = {
    "joint_latencies_s": [[3, 0.001], [9, 0.002], [13, 0.002]],
    "joint_stiffness_scales": [[1, 0.08], [2, 0.125]],
    "joint_margins_ticks": [[1, 0.5]],
    "joint_punch_scales": [[3, 0.3], [4, 0.2]],
    "joint_zero_offsets_ticks": [[5, 1.0], [6, 2.0]],
    "stiffness_scale": 0.05,  # a whole-robot sd: not drawn
}
BODY = {"torso_com_offset_m": [0.004, -0.002, 0.001], "floor_friction": 0.7}


def robot_file(servo=SERVO, sds=SDS, body=BODY):
    return parse_robot_file(
        {"robot": "bioloid-a", "servo": servo, "body": body, "uncertainty": sds}, "test"
    )


RF = robot_file()
BASE = RF.params(1.7)


def test_old_formula_would_round_the_slow_servo():
    assert 0.02 + (0.0515 - 0.02) != 0.0515  # why SERVO holds it


def test_residual_ranges_draw_the_five_and_pin_everything_else_at_the_base():
    r = residual_ranges(BASE)
    for name in RESIDUAL:
        assert getattr(r, name) == tuple(FIELD_RANGES[name])
    assert r.floor_friction == (0.5, 1.1)
    assert r.floor_pitch_rad == r.floor_roll_rad == (-0.035, 0.035)
    assert r.supply_voltage_v == (9.9, 12.6)
    assert r.init_pose_noise_rad == (0.0, 0.035)
    assert r.goal_noise_rad == (0.0, 0.005)
    pinned = {  # by hand, from SERVO and BODY
        "mass_scale": (1.0, 1.0),
        "stall_torque_scale": (1.0, 1.0),
        "compliance_slope": (64,),
        "armature_scale": (1.0, 1.0),
        "gear_friction_scale": (1.0, 1.0),
        "stiffness_scale": (1.0, 1.0),  # a factor on the base's 0.9
        "latency_s": (0.02, 0.02),
        "torso_com_x_m": (0.004, 0.004),
        "torso_com_y_m": (-0.002, -0.002),
        "backlash_rad": (0.004, 0.004),
    }
    assert set(pinned) | set(RESIDUAL) == set(PARAMETERS)
    for name, want in pinned.items():
        assert getattr(r, name) == want, name
    for name, want in NO_SPREAD.items():
        assert getattr(r, name) == want


def test_a_residual_variant_is_the_base_but_for_floor_battery_and_noise():
    for v in variants((7, 0, 3), 6, residual_ranges(BASE), BASE):
        # Everything else, the servo tables included, is the base's exactly.
        assert v.servo.joint_latencies_s == BASE.servo.joint_latencies_s
        assert v.servo.joint_stiffness_scales == BASE.servo.joint_stiffness_scales
        assert v.servo.joint_margins_ticks == BASE.servo.joint_margins_ticks
        assert v.servo.joint_punch_scales == BASE.servo.joint_punch_scales
        assert v.servo.joint_zero_offsets_ticks == BASE.servo.joint_zero_offsets_ticks
        back = replace(
            v,
            servo=replace(v.servo, supply_voltage_v=BASE.servo.supply_voltage_v),
            floor_friction=BASE.floor_friction,
            floor_tilt_rad=BASE.floor_tilt_rad,
            disturbance=Disturbance(),
        )
        assert back == BASE
        assert 0.5 <= v.floor_friction <= 1.1 and 9.9 <= v.servo.supply_voltage_v <= 12.6
        assert all(abs(t) <= 0.035 for t in v.floor_tilt_rad)
        assert v.servo.latency_of(3) == 0.0515
        assert [back.servo.kp_of(i) for i in IDS] == [BASE.servo.kp_of(i) for i in IDS]


def test_widths_are_sqrt3_times_the_rms_of_the_sds():
    w = servo_widths(RF)
    # latency: sds 1, 2, 2 ms: mean square 3e-6, RMS sqrt(3) ms, half-width 3 ms.
    assert w["servo_latency_s"] == pytest.approx(0.003, rel=1e-12)
    # stiffness factors 0.8 and 1.25 with sds 0.08 and 0.125: relative 0.1 each.
    assert w["servo_stiffness_scale"] == pytest.approx(math.sqrt(3) * 0.1, rel=1e-12)
    assert w["servo_deadband_ticks"] == pytest.approx(math.sqrt(3) * 0.5, rel=1e-12)
    # punch: servo 3 has none (factor 0), so only servo 4's 0.2 / 2.0 counts.
    assert w["servo_punch_scale"] == pytest.approx(math.sqrt(3) * 0.1, rel=1e-12)
    # zero offsets: sds 1 and 2 ticks, mean square 2.5.
    assert w["servo_zero_offset_ticks"] == pytest.approx(math.sqrt(7.5), rel=1e-12)
    assert half_width([]) == 0.0
    r = around_identified(RF, BASE)
    a = math.sqrt(3) * 0.1
    assert r.servo_latency_s == pytest.approx((-0.003, 0.003), rel=1e-12)
    assert r.servo_stiffness_scale == pytest.approx((1 - a, 1 + a), rel=1e-12)
    assert r.servo_punch_scale == pytest.approx((1 - a, 1 + a), rel=1e-12)
    assert r.servo_deadband_ticks == pytest.approx((-0.866025, 0.866025), rel=1e-6)
    # Whole-robot values stay pinned, the whole-robot sd (stiffness_scale) included.
    assert {n: getattr(r, n) for n in PARAMETERS} == {
        n: getattr(residual_ranges(BASE), n) for n in PARAMETERS
    }


def test_draws_stay_within_the_widths_around_each_servos_value():
    r = around_identified(RF, BASE)
    wl, ws = r.servo_latency_s[1], r.servo_stiffness_scale[1] - 1
    wd, wz = r.servo_deadband_ticks[1], r.servo_zero_offset_ticks[1]
    lat = {i: [] for i in IDS}
    for v in variants((1, 0, 0), 40, r, BASE):
        s = v.servo
        b = replace(BASE.servo, supply_voltage_v=s.supply_voltage_v)  # torques scale with it
        for i in IDS:
            d = s.latency_of(i) - b.latency_of(i)
            assert -wl - 1e-15 <= d <= wl + 1e-15
            lat[i].append(s.latency_of(i))
            k = s.kp_of(i) / b.kp_of(i)
            assert 1 - ws - 1e-12 <= k <= 1 + ws + 1e-12
            m = s.margin_ticks_of(i)
            assert max(0.0, b.margin_ticks_of(i) - wd) - 1e-12 <= m
            assert m <= b.margin_ticks_of(i) + wd + 1e-12
            z = s.zero_offset_ticks_of(i) - b.zero_offset_ticks_of(i)
            assert -wz - 1e-12 <= z <= wz + 1e-12
        assert s.punch_nm_of(3) == 0.0  # no punch stays none
    # They spread, centred on each servo's own value (the slow servo 3 around 51.5 ms).
    assert max(lat[3]) - min(lat[3]) > wl
    assert abs(sum(lat[3]) / 40 - 0.0515) < wl / 3


def test_a_table_without_sds_spreads_nothing():
    rf = robot_file(sds={"joint_latencies_s": [[3, 0.001]]})
    r = around_identified(rf, rf.params(1.7))
    assert r.servo_latency_s != NO_SPREAD["servo_latency_s"]
    for name in ("servo_stiffness_scale", "servo_deadband_ticks", "servo_punch_scale"):
        assert getattr(r, name) == NO_SPREAD[name]
    plain = robot_file(sds={})
    assert around_identified(plain, plain.params(1.7)) == residual_ranges(plain.params(1.7))


def test_the_centre_of_mass_is_drawn_unless_the_file_gives_it():
    """The stand does not see the torso's centre of mass: drawn at the field ranges
    (+-1 cm, +-0.5 cm) where the file has none, pinned at the file's where it has one."""
    bare = robot_file(body={})
    r = around_identified(bare, bare.params(1.7))
    assert r.torso_com_x_m == (-0.01, 0.01) and r.torso_com_y_m == (-0.005, 0.005)
    xs = [v.torso_com_offset_m[0] for v in variants((2, 0, 0), 40, r, bare.params(1.7))]
    assert min(xs) < -0.005 and max(xs) > 0.005 and all(abs(x) <= 0.01 for x in xs)
    pinned = around_identified(RF, BASE)
    assert pinned.torso_com_x_m == (0.004, 0.004) and pinned.torso_com_y_m == (-0.002, -0.002)
    assert {v.torso_com_offset_m for v in variants((2, 0, 0), 5, pinned, BASE)} == {
        (0.004, -0.002, 0.001)
    }
    assert residual_ranges(bare.params(1.7)).torso_com_x_m == (0.0, 0.0)  # trials: pinned


def test_widths_stay_within_what_randomise_takes():
    rf = robot_file(sds={"joint_latencies_s": [[3, 1.0]], "joint_stiffness_scales": [[1, 5.0]]})
    r = around_identified(rf, rf.params(1.7))
    assert r.servo_latency_s == (BOUNDS["servo_latency_s"][0], BOUNDS["servo_latency_s"][1])
    assert r.servo_stiffness_scale == pytest.approx((0.1, 1.9))


def test_clamping_never_gives_a_negative_latency_or_dead_band():
    assert BOUNDS["servo_latency_s"] == (-0.2, 0.2)
    assert BOUNDS["servo_deadband_ticks"] == (-32.0, 32.0)
    v = apply(
        BASE, {"servo_latency_s": ((13, -0.2), (1, -0.01)), "servo_deadband_ticks": ((4, -32.0),)}
    )
    assert v.servo.latency_of(13) == 0.0 and v.servo.latency_of(1) == pytest.approx(0.01)
    assert v.servo.margin_ticks_of(4) == 0.0
    # Whole ranges reaching below 0: every draw a latency >= 0, some exactly 0.
    rf = robot_file(sds={"joint_latencies_s": [[9, 0.05], [13, 0.05]]})
    base = rf.params(1.7)
    r = around_identified(rf, base)
    assert r.servo_latency_s[0] < -0.05
    got = [v.servo.latency_of(i) for v in variants((2, 0, 0), 30, r, base) for i in IDS]
    assert min(got) == 0.0 and all(x >= 0.0 for x in got)


def test_negative_lower_bounds_are_taken_and_the_defaults_unchanged():
    r = parse_ranges({"servo_latency_s": [-0.01, 0.01], "servo_deadband_ticks": [-1, 1]}, "t")
    assert r.servo_latency_s == (-0.01, 0.01) and r.servo_deadband_ticks == (-1.0, 1.0)
    assert NO_SPREAD["servo_latency_s"] == (0.0, 0.0) == NO_SPREAD["servo_deadband_ticks"]
    with pytest.raises(RangesError, match="servo_latency_s: Input should be greater"):
        parse_ranges({"servo_latency_s": [-0.3, 0.0]}, "t")


def test_a_base_value_randomise_cannot_pin_is_one_line():
    rf = robot_file(body={"torso_com_offset_m": [0.08, 0.0, 0.0]})
    with pytest.raises(RangesError, match="torso_com_x_m") as err:
        residual_ranges(rf.params(1.7))
    assert "\n" not in str(err.value)
