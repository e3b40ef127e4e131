"""Random physics variants of a robot, drawn deterministically from (seed, stage, generation).

Trial t of key (seed, stage, generation) draws only from
``default_rng([seed, stage, generation, t])``, one draw per parameter in
``config.PARAMETERS`` order (a zero-width range still takes its draw). So a variant does
not depend on how many are asked for, in which batch or on which worker, and every
individual of a generation can meet the same K variants (common random numbers).

Example:
  >>> from evogait.robot.params import RobotParams
  >>> a = variants((0, 0, 0), 3, RandomiseConfig(), RobotParams())
  >>> b = variants((0, 0, 0), 5, RandomiseConfig(), RobotParams())
  >>> a == b[:3]
  True
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from evogait.robot.params import Disturbance, RobotParams, with_mass
from evogait.robust.config import NOISE_SEED_AFTER, PARAMETERS, RandomiseConfig, RangesError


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


def draws(rng_key: tuple[int, int, int], k: int, ranges: RandomiseConfig) -> list[dict[str, Any]]:
    """The parameter values of trials 0..k-1 of ``rng_key`` = (seed, stage, generation)."""
    seed, stage, generation = (int(x) for x in rng_key)
    return [draw(np.random.default_rng([seed, stage, generation, t]), ranges) for t in range(k)]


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
    return [apply(base, values) for values in draws(rng_key, k, ranges)]
