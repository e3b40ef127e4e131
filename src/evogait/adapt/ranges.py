"""The trials an adaptation meets: what no calibration fixes, around one identified robot.

``residual_ranges(base)`` draws only what changes from one trial on the robot to the
next and that no identification fixes: the floor (friction, tilt), the battery, the
start pose and the noise on the goals, at the ``field`` ranges (``FIELD_RANGES``);
every other parameter is pinned at ``base``'s own value (zero-width ranges at
``sampler.nominal(base)``, the compliance slope the base's), and the per-servo ranges
spread nothing, so a variant's servos are the base's exactly.

``around_identified(robot_file, base)`` adds what the identification left uncertain:
for each per-servo table of the robot file with standard deviations in its
``[uncertainty]``, one range common to the servos, of half-width w = sqrt(3) * RMS over
the servos of the sd (a uniform of that half-width has the sd's variance), which the
sampler adds to (or multiplies into) each servo's identified value, so each servo's
draws centre on its own value:

    ============================  ===========================  ======================
    robot file table              [randomise] range            range
    ============================  ===========================  ======================
    joint_stiffness_scales        servo_stiffness_scale        (1 - w', 1 + w')
    joint_punch_scales            servo_punch_scale            (1 - w', 1 + w')
    joint_latencies_s             servo_latency_s              (-w, +w) s
    joint_margins_ticks           servo_deadband_ticks         (-w, +w) ticks
    joint_zero_offsets_ticks      servo_zero_offset_ticks      (-w, +w) ticks
    ============================  ===========================  ======================

w' is w of the relative sds (each servo's sd over its identified factor; a factor of 0,
a servo without punch, has none). A latency or dead band drawn below 0 is 0 (the
sampler clamps it). Each half-width stays within what ``[randomise]`` takes (factors
above 0.1 and 0 respectively, latency 0.2 s, dead band 32 ticks, zero 64 ticks).
Whole-robot sds (one number, e.g. ``latency_s``) are not drawn: the base's value stays.

What the stand cannot see is drawn too (``UNMEASURED``): the torso's centre of mass, at
the ``field`` ranges (+-1 cm forward, +-0.5 cm sideways), unless the robot file gives it
(``[body] torso_com_offset_m``, from a whole-robot ``identify`` on the floor), when it is
pinned there. A hanging servo's test does not move the torso, and a walk tuned to a
centre of mass that is off by a centimetre falls: on a synthetic robot 9 mm behind the
model's, an adapted walk survived 6 of 30 trials, and 24 with the centre of mass moved
to the model's.

Example:
  >>> from evogait.robot.params import RobotParams
  >>> residual_ranges(RobotParams()).latency_s
  (0.0174, 0.0174)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from evogait.robot.file import RobotFile
from evogait.robot.params import RobotParams
from evogait.robust.config import (
    BOUNDS,
    FIELD_RANGES,
    NO_SPREAD,
    PARAMETERS,
    RandomiseConfig,
    parse_ranges,
)
from evogait.robust.sampler import nominal

RESIDUAL = (
    "floor_friction",
    "floor_pitch_rad",
    "floor_roll_rad",
    "supply_voltage_v",
    "init_pose_noise_rad",
    "goal_noise_rad",
)
"""The ranges a residual trial draws (the ``field`` ranges): floor friction, floor tilt
(pitch and roll), battery voltage, start-pose error and goal noise."""

UNMEASURED = ("torso_com_x_m", "torso_com_y_m")
"""The ranges ``around_identified`` draws at the ``field`` ranges unless the robot file
sets them: what a calibration on the stand does not measure (the torso's centre of mass,
``[body] torso_com_offset_m``)."""

SCALES = frozenset(
    {
        "mass_scale",
        "stall_torque_scale",
        "armature_scale",
        "gear_friction_scale",
        "stiffness_scale",
    }
)
"""Whole-robot ranges that multiply the base's value: pinned at 1."""

TABLES: Mapping[str, tuple[str, bool]] = MappingProxyType(
    {
        "joint_stiffness_scales": ("servo_stiffness_scale", True),
        "joint_latencies_s": ("servo_latency_s", False),
        "joint_margins_ticks": ("servo_deadband_ticks", False),
        "joint_punch_scales": ("servo_punch_scale", True),
        "joint_zero_offsets_ticks": ("servo_zero_offset_ticks", False),
    }
)
"""Per-servo table of a robot file -> (its [randomise] range, whether it is a factor)."""

SQRT3 = math.sqrt(3.0)
"""Half-width of a uniform over its standard deviation."""


def residual_ranges(base: RobotParams) -> RandomiseConfig:
    """What a trial on ``base`` draws that no calibration fixes (module docstring).

    Args:
      base: the robot the trials are of (its own values are pinned).

    Returns:
      The ranges; RangesError (one line) when one of ``base``'s values lies outside what
      ``[randomise]`` can pin (e.g. a torso CoM shift beyond 5 cm).
    """
    centre = nominal(base)
    table: dict[str, Any] = {}
    for name in PARAMETERS:
        if name in RESIDUAL:
            table[name] = tuple(FIELD_RANGES[name])
        elif name == "compliance_slope":
            table[name] = (int(centre[name]),)
        elif name in SCALES:
            table[name] = (1.0, 1.0)
        else:
            value = float(centre[name])
            table[name] = (value, value)
    table.update({name: tuple(r) for name, r in NO_SPREAD.items()})
    return parse_ranges(table, f"the residual ranges of {base.name}")


def half_width(sds: list[float]) -> float:
    """sqrt(3) x the RMS of ``sds``: the half-width of a uniform of their mean variance
    (0 for none)."""
    if not sds:
        return 0.0
    return SQRT3 * math.sqrt(sum(s * s for s in sds) / len(sds))


def servo_widths(robot_file: RobotFile) -> dict[str, float]:
    """Per ``[randomise]`` per-servo range, the half-width the file's sds give (relative
    for factors), before the bounds; only ranges whose table has sds."""
    out = {}
    for table, (name, factor) in TABLES.items():
        sd = robot_file.uncertainty.get(table)
        if not isinstance(sd, tuple) or not sd:
            continue
        if factor:
            value = dict(robot_file.servo.get(table, ()))
            rel = [float(s) / float(value[i]) for i, s in sd if value.get(i, 0.0) > 0]
            out[name] = half_width(rel)
        else:
            out[name] = half_width([float(s) for _, s in sd])
    return out


def _range(name: str, w: float, factor: bool) -> tuple[float, float]:
    lo, hi = BOUNDS[name]
    if factor:  # 1 -/+ w within the bounds (a factor never reaches 0 where they forbid it)
        w = min(w, 1.0 - lo, hi - 1.0)
        return (max(lo, 1.0 - w), 1.0 + w)  # max: 1 - (1 - lo) may round below lo
    w = min(w, -lo, hi)
    return (-w, w)


def around_identified(robot_file: RobotFile, base: RobotParams) -> RandomiseConfig:
    """``residual_ranges(base)`` plus the per-servo ranges of ``robot_file``'s sds.

    Args:
      robot_file: the identified robot (its ``[servo]`` tables and ``[uncertainty]``).
      base: the robot the trials are of: ``robot_file``'s (``RobotFile.params``), or as
        a compensated gait meets it (``adapt.deadtime.equalised``).

    Returns:
      The ranges (module docstring); a table without sds spreads nothing, and a centre of
      mass the file gives is pinned.
    """
    ranges = residual_ranges(base)
    widths = servo_widths(robot_file)
    factors = {name: factor for name, factor in TABLES.values()}
    update = {name: _range(name, w, factors[name]) for name, w in widths.items() if w > 0}
    if "torso_com_offset_m" not in robot_file.body:
        update.update({name: tuple(FIELD_RANGES[name]) for name in UNMEASURED})
    if not update:
        return ranges
    table = {**ranges.model_dump(), **update}
    return parse_ranges(table, f"the ranges around {robot_file.name or robot_file.robot}")


__all__ = [
    "RESIDUAL",
    "TABLES",
    "UNMEASURED",
    "around_identified",
    "half_width",
    "residual_ranges",
    "servo_widths",
]
