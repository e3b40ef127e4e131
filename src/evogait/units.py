"""AX-12A position units: ticks <-> radians <-> degrees, with the per-servo zero offsets.

One place converts servo values. A joint angle in evogait is the rotation, in radians,
about the joint's "+value" axis of the fact sheet (``reference/bioloid.md`` section 1),
measured from the reference pose (legs straight, arms in a T-pose). An AX-12A covers
1024 ticks over 300 degrees, so one tick is 300/1023 degrees (fact sheet section 5);
tick 512 is the centre. The reference pose sits at tick 512 on every servo except the
Type A hip-yaw servos 7 and 8, which are mounted rotated by 45 degrees and read
358 / 666 with the legs straight (Robotis walk-ready pose, fact sheet section 1).
"""

from __future__ import annotations

import numpy as np

NUM_SERVOS = 18
TICKS_MAX = 1023
TICK_CENTRE = 512
RANGE_DEG = 300.0
DEG_PER_TICK = RANGE_DEG / TICKS_MAX  # 0.29326 deg per tick
RAD_PER_TICK = np.deg2rad(DEG_PER_TICK)  # 0.0051185 rad per tick

# Tick value of each servo (Robotis ID 1..18, index 0 = ID 1) in the reference pose.
ZERO_TICKS = np.full(NUM_SERVOS, float(TICK_CENTRE))
ZERO_TICKS[6] = 358.0  # ID 7, right hip yaw, mounted -45 deg
ZERO_TICKS[7] = 666.0  # ID 8, left hip yaw, mounted +45 deg


def _zero(ids: np.ndarray | None) -> np.ndarray:
    if ids is None:
        return ZERO_TICKS
    return ZERO_TICKS[np.asarray(ids, dtype=int) - 1]


def ticks_to_rad(ticks: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
    """Convert AX-12 ticks to joint angles.

    Args:
      ticks: values with the servo axis last, shape (..., len(ids)) or (..., 18).
      ids: Robotis IDs of the last axis; None means all 18 in ID order.

    Returns:
      Joint angles in radians, same shape.
    """
    return (np.asarray(ticks, dtype=float) - _zero(ids)) * RAD_PER_TICK


def rad_to_ticks(rad: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
    """Convert joint angles in radians to (fractional) AX-12 ticks; inverse of ticks_to_rad."""
    return np.asarray(rad, dtype=float) / RAD_PER_TICK + _zero(ids)


def ticks_to_deg(ticks: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
    """Convert AX-12 ticks to joint angles in degrees."""
    return np.rad2deg(ticks_to_rad(ticks, ids))


def deg_to_ticks(deg: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
    """Convert joint angles in degrees to AX-12 ticks."""
    return rad_to_ticks(np.deg2rad(deg), ids)


UNITS = ("ax12", "rad", "deg")


def to_rad(values: np.ndarray, units: str, ids: np.ndarray | None = None) -> np.ndarray:
    """Convert values in ``units`` ("ax12", "rad" or "deg") to joint radians."""
    if units == "ax12":
        return ticks_to_rad(values, ids)
    if units == "rad":
        return np.asarray(values, dtype=float)
    if units == "deg":
        return np.deg2rad(values)
    raise ValueError(f"unknown units {units!r}; expected one of {', '.join(UNITS)}")


def from_rad(rad: np.ndarray, units: str, ids: np.ndarray | None = None) -> np.ndarray:
    """Convert joint radians to ``units`` ("ax12", "rad" or "deg")."""
    if units == "ax12":
        return rad_to_ticks(rad, ids)
    if units == "rad":
        return np.asarray(rad, dtype=float)
    if units == "deg":
        return np.rad2deg(rad)
    raise ValueError(f"unknown units {units!r}; expected one of {', '.join(UNITS)}")


def servo_range_rad(ids: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Joint-angle interval (lo, hi) in radians reachable by ticks 0..1023."""
    return ticks_to_rad(np.zeros(len(_zero(ids))), ids), ticks_to_rad(
        np.full(len(_zero(ids)), float(TICKS_MAX)), ids
    )
