"""The AX-12A position scale and a given robot's ticks <-> radians.

An AX-12A covers 1024 ticks over 300 degrees, so one tick is 300/1023 degrees (fact
sheet section 5); tick 512 is the centre. A joint angle is measured from the robot's
reference pose, which sits at the robot's ``RobotSpec.zero_ticks``. Every function here
takes the robot; ``evogait.units`` offers the same conversions with the default robot
when none is given. The robot package (its builders) converts here, below the robot
registry that ``units`` looks the default robot up in.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from evogait.robot.spec import RobotSpec

TICKS_MAX = 1023
TICK_CENTRE = 512
RANGE_DEG = 300.0
DEG_PER_TICK = RANGE_DEG / TICKS_MAX  # 0.29326 deg per tick
RAD_PER_TICK = np.deg2rad(DEG_PER_TICK)  # 0.0051185 rad per tick


def zero_ticks(ids: np.ndarray | None, spec: RobotSpec) -> np.ndarray:
    """The tick value of joint angle 0 of each servo.

    Args:
      ids: servo IDs (any shape); None means all of the robot's, in its order.
      spec: the robot.

    Returns:
      Zero ticks, the shape of ``ids`` (or (num_servos,)).
    """
    if ids is None:
        return spec.zero_ticks_array
    return spec.zero_ticks_array[spec.index(ids).reshape(np.shape(ids))]


def ticks_to_rad(ticks: np.ndarray, ids: np.ndarray | None, spec: RobotSpec) -> np.ndarray:
    """Convert AX-12 ticks to joint angles.

    Args:
      ticks: values with the servo axis last, shape (..., len(ids)) or (..., num_servos).
      ids: servo IDs of the last axis; None means all of the robot's, in its order.
      spec: the robot whose zero ticks apply.

    Returns:
      Joint angles in radians, same shape.
    """
    return (np.asarray(ticks, dtype=float) - zero_ticks(ids, spec)) * RAD_PER_TICK


def rad_to_ticks(rad: np.ndarray, ids: np.ndarray | None, spec: RobotSpec) -> np.ndarray:
    """Convert joint angles in radians to (fractional) AX-12 ticks; inverse of ticks_to_rad.

    Args:
      rad: joint angles, the servo axis last.
      ids: servo IDs of the last axis; None means all of the robot's, in its order.
      spec: the robot whose zero ticks apply.

    Returns:
      Ticks, same shape.
    """
    return np.asarray(rad, dtype=float) / RAD_PER_TICK + zero_ticks(ids, spec)


def tick_limits(ids: np.ndarray | None, spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """Commandable tick interval (lo, hi) of each servo (Type A: 0..1023 everywhere).

    Args:
      ids: servo IDs; None means all of the robot's, in its order.
      spec: the robot.

    Returns:
      (lo, hi), each (len(ids),) ticks.
    """
    limits = spec.tick_limits_array if ids is None else spec.tick_limits_array[spec.index(ids)]
    return limits[:, 0].copy(), limits[:, 1].copy()


def servo_range_rad(ids: np.ndarray | None, spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """Joint-angle interval (lo, hi) in radians reachable by the servos' tick limits.

    Args:
      ids: servo IDs; None means all of the robot's, in its order.
      spec: the robot.

    Returns:
      (lo, hi), each (len(ids),) rad.
    """
    lo, hi = tick_limits(ids, spec)
    return ticks_to_rad(lo, ids, spec), ticks_to_rad(hi, ids, spec)


__all__ = [
    "DEG_PER_TICK",
    "RAD_PER_TICK",
    "RANGE_DEG",
    "TICKS_MAX",
    "TICK_CENTRE",
    "rad_to_ticks",
    "servo_range_rad",
    "tick_limits",
    "ticks_to_rad",
    "zero_ticks",
]
