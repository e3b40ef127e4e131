"""Random physics variants of a robot, drawn deterministically from (seed, stage, generation).

Trial t of key (seed, stage, generation) draws only from
``default_rng([seed, stage, generation, t])``, one draw per parameter in
``config.PARAMETERS`` order (a zero-width range still takes its draw). So a variant does
not depend on how many are asked for, in which batch or on which worker, and every
individual of a generation can meet the same K variants (common random numbers).
Each servo of the robot then draws its own values of the per-servo ranges
(``config.SERVO_PARAMETERS``, in that order) from
``default_rng([seed, stage, generation, t, servo ID])``: the trial's own draws never
change, and a variant holds per-servo values only for ranges that spread the servos
(those other than ``config.NO_SPREAD``, the defaults).

Example:
  >>> from evogait.robot.params import RobotParams
  >>> a = variants((0, 0, 0), 3, RandomiseConfig(), RobotParams())
  >>> b = variants((0, 0, 0), 5, RandomiseConfig(), RobotParams())
  >>> a == b[:3]
  True
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from evogait.robot.params import Disturbance, RobotParams, ServoParams, with_mass
from evogait.robust.config import (
    NO_SPREAD,
    NOISE_SEED_AFTER,
    PARAMETERS,
    SERVO_PARAMETERS,
    RandomiseConfig,
    RangesError,
)


def nominal(base: RobotParams) -> dict[str, Any]:
    """The value of every randomised parameter that leaves ``base`` as it is."""
    return {
        "mass_scale": 1.0,
        "floor_friction": base.floor_friction,
        "stall_torque_scale": 1.0,
        "compliance_slope": base.servo.compliance_slope,
        "armature_scale": 1.0,
        "gear_friction_scale": 1.0,
        "supply_voltage_v": base.servo.supply_voltage_v,
        "stiffness_scale": 1.0,
        "latency_s": base.servo.latency_s,
        "torso_com_x_m": base.torso_com_offset_m[0],
        "torso_com_y_m": base.torso_com_offset_m[1],
        "floor_pitch_rad": base.floor_tilt_rad[1],
        "floor_roll_rad": base.floor_tilt_rad[0],
        "init_pose_noise_rad": base.disturbance.init_pose_noise_rad,
        "goal_noise_rad": base.disturbance.goal_noise_rad,
        "noise_seed": base.disturbance.seed,
        "backlash_rad": base.servo.backlash_rad,
    }


def apply(base: RobotParams, values: dict[str, Any]) -> RobotParams:
    """``base`` with the given parameters (a subset of ``PARAMETERS``) changed.

    Raises RangesError (one line) for a total mass outside what a robot can have.
    """
    v = {**nominal(base), **values}
    servo = base.servo
    servo = replace(
        servo,
        stall_torque_nm=servo.stall_torque_nm * v["stall_torque_scale"],
        compliance_slope=int(v["compliance_slope"]),
        armature_kgm2=servo.armature_kgm2 * v["armature_scale"],
        frictionloss_nm=servo.frictionloss_nm * v["gear_friction_scale"],
        supply_voltage_v=float(v["supply_voltage_v"]),
        stiffness_scale=servo.stiffness_scale * float(v["stiffness_scale"]),
        latency_s=float(v["latency_s"]),
        backlash_rad=float(v["backlash_rad"]),
    )
    if any(name in values for name in SERVO_PARAMETERS) or servo.joint_latencies_s:
        servo = _per_servo(base, servo, values)
    noise = Disturbance(float(v["init_pose_noise_rad"]), float(v["goal_noise_rad"]))
    if noise.active:  # the seed matters only with noise: without, the base robot exactly
        noise = replace(noise, seed=int(v["noise_seed"]))
    params = replace(
        base,
        servo=servo,
        floor_friction=float(v["floor_friction"]),
        torso_com_offset_m=(
            float(v["torso_com_x_m"]),
            float(v["torso_com_y_m"]),
            base.torso_com_offset_m[2],
        ),
        floor_tilt_rad=(float(v["floor_roll_rad"]), float(v["floor_pitch_rad"])),
        disturbance=noise,
    )
    if v["mass_scale"] == 1.0:
        return params
    try:
        return with_mass(params, base.mass_kg * v["mass_scale"])
    except ValueError as exc:
        raise RangesError(f"mass_scale {v['mass_scale']:g} of {base.mass_kg:g} kg: {exc}") from None


def _per_servo(base: RobotParams, servo: ServoParams, values: dict[str, Any]) -> ServoParams:
    """``servo`` (the variant's, whole-robot values applied) with the per-servo values.

    Each per-servo value combines with the base robot's own unit: stiffness and punch
    factors multiply its factor, the dead band adds to its margin, the zero offset to its
    offset, and the extra latency to its latency, which keeps its distance from the
    common latency when that is drawn (and is the unit's own latency exactly, plus the
    draw, when the common latency is not). A latency or dead band that a negative draw
    takes below 0 is 0. A table keeps only the servos that differ from the model's
    servo. RangesError (one line) for a servo ID the robot does not have.
    """
    ids = base.spec.servo_ids
    got = {name: dict(values.get(name, ())) for name in SERVO_PARAMETERS}
    for name, per in got.items():
        unknown = [sid for sid in per if sid not in ids]
        if unknown:
            raise RangesError(f"{name}: servo ID {unknown[0]} is not one of {base.spec.name}'s")
    b = base.servo

    def table(value_of: Callable[[int], float], neutral: float) -> tuple[tuple[int, float], ...]:
        pairs = ((sid, float(value_of(sid))) for sid in ids)
        return tuple((sid, x) for sid, x in pairs if x != neutral)

    stiff, late = got["servo_stiffness_scale"], got["servo_latency_s"]
    dead, punch = got["servo_deadband_ticks"], got["servo_punch_scale"]
    zero = got["servo_zero_offset_ticks"]

    def latency(i: int) -> float:
        if servo.latency_s == b.latency_s:  # the common latency kept: each unit's own exactly
            return _clamped(b.latency_of(i) + late.get(i, 0.0))
        return _clamped(servo.latency_s + (b.latency_of(i) - b.latency_s) + late.get(i, 0.0))

    return replace(
        servo,
        joint_stiffness_scales=table(
            lambda i: _factor(b.joint_stiffness_scales, i) * stiff.get(i, 1.0), 1.0
        ),
        joint_latencies_s=table(latency, servo.latency_s),
        joint_margins_ticks=table(
            lambda i: _clamped(b.margin_ticks_of(i) + dead.get(i, 0.0)), servo.compliance_margin
        ),
        joint_punch_scales=table(
            lambda i: _factor(b.joint_punch_scales, i) * punch.get(i, 1.0), 1.0
        ),
        joint_zero_offsets_ticks=table(lambda i: b.zero_offset_ticks_of(i) + zero.get(i, 0.0), 0.0),
    )


def _clamped(value: float) -> float:
    """``value``, or 0 where it is negative: a latency or a dead band is never below 0
    (a negative per-servo range around an identified unit may reach below)."""
    return value if value >= 0 else 0.0


def _factor(pairs: tuple[tuple[int, float], ...], servo_id: int) -> float:
    """The factor ``pairs`` give ``servo_id`` (1 if none)."""
    return dict(pairs).get(servo_id, 1.0)


def draw(rng: np.random.Generator, ranges: RandomiseConfig) -> dict[str, Any]:
    """One value per parameter, in ``PARAMETERS`` order: uniform in a range, or a choice;
    then the seed of the variant's noise."""
    out: dict[str, Any] = {}
    for name in PARAMETERS:
        spec = getattr(ranges, name)
        if name == "compliance_slope":
            out[name] = int(spec[int(rng.integers(len(spec)))])
        else:
            out[name] = float(rng.uniform(spec[0], spec[1]))
        if name == NOISE_SEED_AFTER:
            out["noise_seed"] = int(rng.integers(2**31))
    return out


def servo_draws(
    rng_key: tuple[int, int, int], trial: int, ranges: RandomiseConfig, servo_ids: Sequence[int]
) -> dict[str, tuple[tuple[int, float], ...]]:
    """Per-servo values of trial ``trial`` of ``rng_key`` = (seed, stage, generation).

    Servo i draws one value per ``SERVO_PARAMETERS`` range, in that order, uniform in it,
    from ``default_rng([seed, stage, generation, trial, i])`` (every range takes its
    draw, so narrowing one leaves the others).

    Returns:
      {name: ((servo ID, value), ...) in ``servo_ids`` order} for each range that spreads
      the servos (not its ``NO_SPREAD`` default); {} when none does.
    """
    spread = [name for name in SERVO_PARAMETERS if getattr(ranges, name) != NO_SPREAD[name]]
    if not spread:
        return {}
    seed, stage, generation = (int(x) for x in rng_key)
    out: dict[str, list[tuple[int, float]]] = {name: [] for name in SERVO_PARAMETERS}
    for sid in servo_ids:
        rng = np.random.default_rng([seed, stage, generation, int(trial), int(sid)])
        for name in SERVO_PARAMETERS:
            lo, hi = getattr(ranges, name)
            out[name].append((int(sid), float(rng.uniform(lo, hi))))
    return {name: tuple(out[name]) for name in spread}


def draws(
    rng_key: tuple[int, int, int],
    k: int,
    ranges: RandomiseConfig,
    servo_ids: Sequence[int] | None = None,
) -> list[dict[str, Any]]:
    """The parameter values of trials 0..k-1 of ``rng_key`` = (seed, stage, generation):
    ``draw`` of each trial's generator, then ``servo_draws`` for the servos
    ``servo_ids`` (None: the default robot's)."""
    seed, stage, generation = (int(x) for x in rng_key)
    if servo_ids is None:
        from evogait.robot import default_robot

        servo_ids = default_robot().servo_ids
    return [
        {
            **draw(np.random.default_rng([seed, stage, generation, t]), ranges),
            **servo_draws(rng_key, t, ranges, servo_ids),
        }
        for t in range(k)
    ]


def variants(
    rng_key: tuple[int, int, int], k: int, ranges: RandomiseConfig, base: RobotParams
) -> list[RobotParams]:
    """K random variants of ``base``.

    Args:
      rng_key: (seed, stage, generation), non-negative integers.
      k: number of variants (trials 0..k-1).
      ranges: what each parameter may take.
      base: the nominal robot; scales multiply its values.

    Returns:
      One RobotParams per trial, in trial order; trial t is the same for every k > t.
    """
    return [apply(base, values) for values in draws(rng_key, k, ranges, base.spec.servo_ids)]
