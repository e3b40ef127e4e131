"""Checks of the values a user gives: numbers, integers, counts, servo IDs, short reprs.

Each check returns the value in its checked form or raises ValueError with one line
naming ``what`` was wrong (callers add the file or flag). ``short_repr`` quotes a bad
value in such a line, safely for an int of any size. Gaits, robot files and configs
share these; this module imports nothing else of evogait (a ``RobotSpec`` is only
passed in).
"""

from __future__ import annotations

import math
import operator
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from evogait.robot.spec import RobotSpec


def short_repr(value: Any, limit: int = 40) -> str:
    """repr() cut to ``limit`` characters; safe for ints of any size.

    Args:
      value: anything.
      limit: most characters returned.

    Returns:
      The repr, "..." ending a cut one; "<integer of N digits>" for a huge int.
    """
    if isinstance(value, int) and value.bit_length() > 3 * limit:
        return f"<integer of {_digits(value)} digits>"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _digits(value: int) -> int:
    """Decimal digits of an int, without str() (which refuses more than 4300)."""
    return max(1, math.ceil(abs(value).bit_length() * math.log10(2)))


def as_number(value: Any, what: str) -> float:
    """A finite real number (bool and str rejected) as float.

    Args:
      value: the value to check.
      what: its name in the message.

    Returns:
      ``value`` as a float; ValueError if it is not a finite real number.
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.number):
        raise ValueError(f"{what} must be a number, got {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:  # an int of hundreds of digits
        raise ValueError(f"{what} must be finite, got {short_repr(value)}") from None
    if not math.isfinite(number):
        raise ValueError(f"{what} must be finite, got {number}")
    return number


def as_int(value: Any, what: str) -> int:
    """A true integer (not a bool or a float), or ValueError naming ``what``.

    Args:
      value: the value to check.
      what: its name in the message.

    Returns:
      ``value`` as an int.
    """
    if isinstance(value, bool):
        raise ValueError(f"{what} must be an integer, got {value!r}")
    try:
        return operator.index(value)
    except TypeError:
        raise ValueError(f"{what} must be an integer, got {short_repr(value)}") from None


def as_count(value: Any, what: str, minimum: int = 1, maximum: int | None = None) -> int:
    """An integer in minimum..maximum (no upper bound for None).

    Args:
      value: the value to check.
      what: its name in the message.
      minimum: smallest allowed.
      maximum: largest allowed; None = no bound.

    Returns:
      ``value`` as an int.
    """
    count = as_int(value, what)
    if count < minimum:
        raise ValueError(f"{what} must be >= {minimum}, got {short_repr(count)}")
    if maximum is not None and count > maximum:
        raise ValueError(f"{what} must be <= {maximum}, got {short_repr(count)}")
    return count


def as_servo_id(value: Any, what: str, robot: RobotSpec) -> int:
    """One of the robot's servo IDs (Type A: an int in 1..18).

    Args:
      value: the value to check.
      what: its name in the message.
      robot: the robot whose IDs are allowed.

    Returns:
      ``value`` as an int.
    """
    motor_id = as_int(value, f"{what}: servo ID")
    if not robot.has_servo(motor_id):
        raise ValueError(f"{what}: servo ID {short_repr(motor_id)} is outside {robot.id_text}")
    return motor_id


__all__ = ["as_count", "as_int", "as_number", "as_servo_id", "short_repr"]
