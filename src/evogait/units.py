"""AX-12A position units: ticks <-> radians <-> degrees, with each robot's zero offsets.

One place converts servo values. A joint angle in evogait is the rotation, in radians,
about the joint's "+value" axis of the fact sheet (``reference/bioloid.md`` section 1),
measured from the robot's reference pose (Type A: legs straight, arms in a T-pose). An
AX-12A covers 1024 ticks over 300 degrees, so one tick is 300/1023 degrees (fact sheet
section 5); tick 512 is the centre. Where the reference pose sits in ticks is the
robot's: ``RobotSpec.zero_ticks`` (Type A: 512 everywhere but the hip-yaw servos 7/8,
mounted rotated by 45 degrees, at 358 / 666). Every conversion takes the robot as
``robot=``; None means the default robot (``evogait.robot.DEFAULT_ROBOT``). The
arithmetic and the AX-12A's scale are ``evogait.ax12``'s, which the robot package itself
converts with (this module looks the default robot up in its registry).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from evogait import ax12
from evogait.ax12 import DEG_PER_TICK, RAD_PER_TICK, RANGE_DEG, TICK_CENTRE, TICKS_MAX
from evogait.robot.registry import default_robot

if TYPE_CHECKING:
    from evogait.robot.spec import RobotSpec


def _spec(robot: RobotSpec | None) -> RobotSpec:
    return default_robot() if robot is None else robot


def ticks_to_rad(
    ticks: np.ndarray, ids: np.ndarray | None = None, *, robot: RobotSpec | None = None
) -> np.ndarray:
    """Convert AX-12 ticks to joint angles.

    Args:
      ticks: values with the servo axis last, shape (..., len(ids)) or (..., num_servos).
      ids: servo IDs of the last axis; None means all of the robot's, in its order.
      robot: the robot whose zero ticks apply; None = the default robot.

    Returns:
      Joint angles in radians, same shape.
    """
    return ax12.ticks_to_rad(ticks, ids, _spec(robot))


def rad_to_ticks(
    rad: np.ndarray, ids: np.ndarray | None = None, *, robot: RobotSpec | None = None
) -> np.ndarray:
    """Convert joint angles in radians to (fractional) AX-12 ticks; inverse of ticks_to_rad."""
    return ax12.rad_to_ticks(rad, ids, _spec(robot))


def ticks_to_deg(
    ticks: np.ndarray, ids: np.ndarray | None = None, *, robot: RobotSpec | None = None
) -> np.ndarray:
    """Convert AX-12 ticks to joint angles in degrees."""
    return np.rad2deg(ticks_to_rad(ticks, ids, robot=robot))


def deg_to_ticks(
    deg: np.ndarray, ids: np.ndarray | None = None, *, robot: RobotSpec | None = None
) -> np.ndarray:
    """Convert joint angles in degrees to AX-12 ticks."""
    return rad_to_ticks(np.deg2rad(deg), ids, robot=robot)


UNITS = ("ax12", "rad", "deg")


def to_rad(
    values: np.ndarray,
    units: str,
    ids: np.ndarray | None = None,
    *,
    robot: RobotSpec | None = None,
) -> np.ndarray:
    """Convert values in ``units`` ("ax12", "rad" or "deg") to joint radians."""
    if units == "ax12":
        return ticks_to_rad(values, ids, robot=robot)
    if units == "rad":
        return np.asarray(values, dtype=float)
    if units == "deg":
        return np.deg2rad(values)
    raise ValueError(f"unknown units {units!r}; expected one of {', '.join(UNITS)}")


def from_rad(
    rad: np.ndarray,
    units: str,
    ids: np.ndarray | None = None,
    *,
    robot: RobotSpec | None = None,
) -> np.ndarray:
    """Convert joint radians to ``units`` ("ax12", "rad" or "deg")."""
    if units == "ax12":
        return rad_to_ticks(rad, ids, robot=robot)
    if units == "rad":
        return np.asarray(rad, dtype=float)
    if units == "deg":
        return np.rad2deg(rad)
    raise ValueError(f"unknown units {units!r}; expected one of {', '.join(UNITS)}")


def tick_limits(
    ids: np.ndarray | None = None, *, robot: RobotSpec | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Commandable tick interval (lo, hi) of each servo (Type A: 0..1023 everywhere)."""
    return ax12.tick_limits(ids, _spec(robot))


def servo_range_rad(
    ids: np.ndarray | None = None, *, robot: RobotSpec | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Joint-angle interval (lo, hi) in radians reachable by the servos' tick limits."""
    return ax12.servo_range_rad(ids, _spec(robot))


__all__ = [
    "DEG_PER_TICK",
    "RAD_PER_TICK",
    "RANGE_DEG",
    "TICKS_MAX",
    "TICK_CENTRE",
    "UNITS",
    "deg_to_ticks",
    "from_rad",
    "rad_to_ticks",
    "servo_range_rad",
    "tick_limits",
    "ticks_to_deg",
    "ticks_to_rad",
    "to_rad",
]
