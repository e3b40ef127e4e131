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
import re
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


def parse_number(value: Any, kind: type = float, lo: float | None = None, hi: float | None = None):
    """``value`` (text or a number) as a finite ``kind`` within lo..hi, as every numeric
    flag is parsed; ValueError with one line (the value shown shortened) otherwise.

    Args:
      value: the text of a flag, or a number (a numpy scalar is taken as its value).
      kind: ``int`` (a whole number) or ``float``.
      lo: smallest allowed, None for no bound.
      hi: largest allowed, None for no bound.

    Returns:
      The number.
    """
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        raise ValueError(f"{value!r} is not a number")
    if isinstance(value, kind):
        number = value
    else:
        text = str(value).strip()
        try:
            number = int(text, 10) if kind is int else float(text)
        except ValueError:
            if kind is int and _DIGITS.fullmatch(text):  # past int()'s 4300 digits
                raise ValueError(
                    f"{shown_value(text, quote=False)} is outside {_bounds(kind, lo, hi)}"
                ) from None
            what = "a whole number" if kind is int else "a number"
            raise ValueError(f"{shown_value(text)} is not {what}") from None
        except OverflowError:
            raise ValueError(f"{shown_value(text)} is out of range") from None
    if kind is float and not math.isfinite(number):
        raise ValueError(f"{shown_value(value)} is not a finite number")
    if (lo is not None and number < lo) or (hi is not None and number > hi):
        raise ValueError(f"{shown_value(value, quote=False)} is outside {_bounds(kind, lo, hi)}")
    return number


def _bounds(kind: type, lo: float | None, hi: float | None) -> str:
    low, high = (None if b is None else f"{b:d}" if kind is int else f"{b:g}" for b in (lo, hi))
    if low is not None and high is not None:
        return f"{low}..{high}"
    return f">= {low}" if low is not None else f"<= {high}"


_DIGITS = re.compile(r"[+-]?[0-9][0-9_]*")
SHOWN_CHARS = 40
"""The most characters of a flag's value an error message repeats."""


def shown_value(value: Any, quote: bool = True) -> str:
    """A flag's value as an error message repeats it: at most SHOWN_CHARS characters,
    and the length of a longer one (``'99999999...' (5000 characters)``).

    Args:
      value: the value as given (a string) or as parsed (a number of any size).
      quote: quote a string as repr() does ('x'); False: as given (1e9 is outside ...).

    Returns:
      The text to put in the message.
    """
    if not isinstance(value, (str, float)):
        return short_repr(value, SHOWN_CHARS)  # an int of any size: no str() of it
    text = str(value)
    shown = repr(text) if quote else text
    if len(shown) <= SHOWN_CHARS:
        return shown
    return f"{shown[: SHOWN_CHARS - 3]}... ({len(text)} characters)"


__all__ = [
    "SHOWN_CHARS",
    "as_count",
    "as_int",
    "as_number",
    "as_servo_id",
    "parse_number",
    "short_repr",
    "shown_value",
]
