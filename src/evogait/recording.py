"""Recordings of a real (or emulated) robot: what was sent, what the servos reported, when.

A recording is data only: a versioned JSON document, validated when it is read (one
line and ``RecordingError`` for anything wrong, never a traceback). ``evogait record``
writes it; ``evogait identify`` fits the simulator to it.

Layout (every array is a JSON list, row-major; times in s from the start, monotonic):

    {"format": "evogait-recording", "format_version": 1,
     "robot": "bioloid-a", "kind": "gait" | "step",
     "servo_ids": [1, ..., 18],            # servos commanded, in the goal columns' order
     "sampled_ids": [7, 9, ...],           # servos read, in the sample columns' order
     "goal_t_s": [...],                    # (G,) when each goal row was sent
     "goal_ticks": [[...], ...],           # (G, len(servo_ids)) goal positions sent
     "goal_slope": [...],                  # (G,) compliance slope in force (ticks)
     "sample_t_s": [[...], ...],           # (S, len(sampled_ids)) when each read returned
     "position_ticks": [[...], ...],       # (S, k) present position (address 36)
     "speed": [[...], ...] | null,         # (S, k) present speed, signed units (38)
     "load": [[...], ...] | null,          # (S, k) present load, signed units (40)
     "voltage_v": [[...], ...] | null,     # (S, k) supply voltage (42), NaN written as null
     "mass_kg": 1.7 | null,
     "calibration": {...},                 # the calibration file's content used
     "settings": {...}}                    # free-form: gait, cycles, baud, rates, test ...

Example:
  >>> rec = Recording(robot="bioloid-a", kind="step", servo_ids=(1,), sampled_ids=(1,),
  ...     goal_t_s=np.array([0.0]), goal_ticks=np.array([[512]]), goal_slope=np.array([32]),
  ...     sample_t_s=np.array([[0.01]]), position_ticks=np.array([[511]]))
  >>> recording_from_dict(recording_to_dict(rec)).position_ticks.tolist()
  [[511]]
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evogait.atomic import atomic_write_text
from evogait.errors import InputError
from evogait.robot import ROBOTS
from evogait.transfer.errors import HardwareError
from evogait.units import TICKS_MAX
from evogait.userfile import load_json

FORMAT = "evogait-recording"
FORMAT_VERSION = 1
KINDS = ("gait", "step")
SLOPES = (2, 4, 8, 16, 32, 64, 128)
MAX_RECORDING_BYTES = 256 * 1024 * 1024
"""Largest recording file read (an hour of 18 servos at 50 Hz is about 60 MB)."""
MAX_ROWS = 10_000_000
"""Most goal or sample rows. No saved recording reaches it: ``save_recording`` writes at
least 27 bytes a sample row (time, position, speed, load, voltage), so a file within
MAX_RECORDING_BYTES holds under 10 million; a real bus reads one servo at most some
1,000 times a second (a 1 ms USB latency timer), 3.6 million in an hour."""
MAX_TIME_S = 86_400.0
"""Latest time in a recording, s from its first goal: a day. No real recording reaches
it: ``evogait record`` reads as fast as the bus allows (40 full samples/s and more), so
its file passes MAX_RECORDING_BYTES within a few hours."""
SIGNED_MAX = 1023
"""Present speed and load (addresses 38, 40): a 10-bit magnitude and a direction bit."""
VOLTAGE_MAX_V = 25.5
"""Present voltage (address 42): one byte of tenths of a volt."""
MASS_RANGE_KG = (0.1, 10.0)
MAX_NUMBER = 2.0**53
"""Largest magnitude of a number in ``calibration`` and ``settings`` (exact as a float)."""


class RecordingError(HardwareError, InputError):
    """A recording that cannot be used; the message is one line naming the field."""


@dataclass(frozen=True)
class Recording:
    """One recording session (see the module docstring for the meaning of each field)."""

    robot: str
    kind: str
    servo_ids: tuple[int, ...]
    sampled_ids: tuple[int, ...]
    goal_t_s: np.ndarray
    goal_ticks: np.ndarray
    goal_slope: np.ndarray
    sample_t_s: np.ndarray
    position_ticks: np.ndarray
    speed: np.ndarray | None = None
    load: np.ndarray | None = None
    voltage_v: np.ndarray | None = None
    mass_kg: float | None = None
    calibration: Mapping[str, Any] = field(default_factory=dict)
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_recording(self)

    @property
    def duration_s(self) -> float:
        """Time from the first goal to the last sample."""
        return float(max(self.goal_t_s[-1], np.nanmax(self.sample_t_s)) - self.goal_t_s[0])

    @property
    def sample_rate_hz(self) -> float:
        """Full samples (every sampled servo read once) per second."""
        if self.sample_t_s.shape[0] < 2:
            return 0.0
        span = float(self.sample_t_s[-1, -1] - self.sample_t_s[0, 0])
        return (self.sample_t_s.shape[0] - 1) / span if span > 0 else 0.0


def _fail(field_name: str, why: str) -> RecordingError:
    return RecordingError(f"recording: {field_name}: {why}")


def _ids(value: Any, name: str, robot: str) -> tuple[int, ...]:
    known = set(ROBOTS[robot].servo_ids)
    if (
        not isinstance(value, list | tuple)
        or not value
        or any(isinstance(v, bool) or not isinstance(v, int | np.integer) for v in value)
    ):
        raise _fail(name, "must be a non-empty list of servo IDs")
    if len(value) > len(known):
        raise _fail(name, f"must be distinct servo IDs of {robot}")
    out = tuple(int(v) for v in value)
    if len(set(out)) != len(out) or not set(out) <= known:
        raise _fail(name, f"must be distinct servo IDs of {robot}")
    return out


def _show(value: Any) -> str:
    """A value for a message: its repr, cut to 40 characters."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


_NUMBER_TYPES = (int, float, np.integer, np.floating)


def _is_number(x: Any) -> bool:
    return isinstance(x, _NUMBER_TYPES) and not isinstance(x, bool | np.bool_)


def _array(
    value: Any,
    name: str,
    shape: tuple[int | None, ...],
    bounds: tuple[float, float],
    nullable: bool = False,
    what: str = "",
):
    """A float array of ``shape`` (None = any length) of numbers within ``bounds`` (null
    = NaN if ``nullable``); None if ``value`` is None. RecordingError (one line) else,
    saying the field ``must be {what}`` for a number out of bounds."""
    what = what or f"numbers within {bounds[0]:g}..{bounds[1]:g}"
    if value is None:
        return None
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise _fail(name, "must be an array of numbers")
    if len(value) > MAX_ROWS:
        raise _fail(name, f"has more than {MAX_ROWS} rows")
    if len(shape) == 1:
        if not all(_is_number(x) for x in value):
            raise _fail(name, "must be an array of numbers")
        rows = value
    else:
        if not all(isinstance(row, list | tuple) for row in value) or not all(
            _is_number(x) or (nullable and x is None) for row in value for x in row
        ):
            raise _fail(name, "must be an array of rows of numbers")
        rows = [[math.nan if x is None else x for x in row] for row in value] if nullable else value
    try:
        arr = np.array(rows, dtype=float)
    except OverflowError:
        raise _fail(name, f"must be {what}") from None
    except (TypeError, ValueError):
        raise _fail(name, "must be an array of numbers") from None
    if arr.ndim != len(shape) or any(
        s is not None and a != s for a, s in zip(arr.shape, shape, strict=True)
    ):
        raise _fail(name, f"has shape {arr.shape}, expected {tuple(shape)}")
    bad = ~np.isfinite(arr) & ~(np.isnan(arr) if nullable else False)
    if bad.any():
        raise _fail(name, "must be finite")
    with np.errstate(invalid="ignore"):
        if (arr < bounds[0]).any() or (arr > bounds[1]).any():
            raise _fail(name, f"must be {what}")
    return arr


def _check_free_form(value: Any, name: str) -> None:
    """``calibration`` and ``settings``: JSON objects whose numbers are finite and at most
    MAX_NUMBER in magnitude (walked without recursion)."""
    if not isinstance(value, dict):
        raise _fail(name, "must be an object")
    stack = [value]
    while stack:
        item = stack.pop()
        children = item.values() if isinstance(item, dict) else item
        for child in children:
            if isinstance(child, dict | list | tuple):
                stack.append(child)
            elif _is_number(child) and not abs(child) <= MAX_NUMBER:  # NaN fails too
                raise _fail(name, f"numbers must be finite, at most {MAX_NUMBER:g} in magnitude")


def check_recording(rec: Recording) -> None:
    """Refuse (one line) a recording whose fields do not fit together or hold a number
    out of its field's range (module docstring; the MAX_* bounds)."""
    if not isinstance(rec.robot, str) or rec.robot not in ROBOTS:
        raise _fail("robot", f"unknown robot {_show(rec.robot)}")
    if not isinstance(rec.kind, str) or rec.kind not in KINDS:
        raise _fail("kind", f"must be one of {', '.join(KINDS)}, got {_show(rec.kind)}")
    g, s = rec.goal_t_s.shape[0], rec.sample_t_s.shape[0]
    if g < 1 or s < 1:
        raise _fail("goal_t_s", "a recording needs at least one goal and one sample")
    if g > MAX_ROWS or s > MAX_ROWS:
        raise _fail("goal_t_s" if g > MAX_ROWS else "sample_t_s", f"has more than {MAX_ROWS} rows")
    if rec.goal_t_s.shape != (g,):
        raise _fail("goal_t_s", f"has shape {rec.goal_t_s.shape}, expected ({g},)")
    if rec.goal_ticks.shape != (g, len(rec.servo_ids)):
        raise _fail(
            "goal_ticks", f"has shape {rec.goal_ticks.shape}, expected ({g}, {len(rec.servo_ids)})"
        )
    if rec.goal_slope.shape != (g,) or not np.isin(rec.goal_slope, SLOPES).all():
        raise _fail(
            "goal_slope", f"must be one AX-12 slope ({', '.join(map(str, SLOPES))}) per goal row"
        )
    k = len(rec.sampled_ids)
    for name in ("sample_t_s", "position_ticks", "speed", "load", "voltage_v"):
        arr = getattr(rec, name)
        if arr is not None and arr.shape != (s, k):
            raise _fail(name, f"has shape {arr.shape}, expected ({s}, {k})")
    for name in ("goal_t_s", "sample_t_s"):
        arr = getattr(rec, name)
        if not np.isfinite(arr).all() or (arr < 0).any() or (arr > MAX_TIME_S).any():
            raise _fail(name, f"times must be 0..{MAX_TIME_S:g} s")
    whole = (
        ("goal_ticks", rec.goal_ticks, 0, TICKS_MAX),
        ("position_ticks", rec.position_ticks, 0, TICKS_MAX),
        ("speed", rec.speed, -SIGNED_MAX, SIGNED_MAX),
        ("load", rec.load, -SIGNED_MAX, SIGNED_MAX),
    )
    for name, arr, lo, hi in whole:
        if arr is None:
            continue
        if (
            not np.isfinite(arr).all()
            or (arr < lo).any()
            or (arr > hi).any()
            or (arr != np.round(arr)).any()
        ):
            what = "ticks" if name.endswith("ticks") else "register units"
            raise _fail(name, f"must be whole {what} {lo}..{hi}")
    if rec.voltage_v is not None:
        v = rec.voltage_v[~np.isnan(rec.voltage_v)]
        if not np.isfinite(v).all() or (v < 0).any() or (v > VOLTAGE_MAX_V).any():
            raise _fail("voltage_v", f"must be 0..{VOLTAGE_MAX_V:g} V or null")
    if (np.diff(rec.goal_t_s) < 0).any() or (np.diff(rec.sample_t_s.ravel()) < 0).any():
        raise _fail("goal_t_s", "times must not decrease")
    lo, hi = MASS_RANGE_KG
    if rec.mass_kg is not None and not lo <= rec.mass_kg <= hi:  # NaN fails too
        raise _fail("mass_kg", f"must be {lo:g}..{hi:g} kg, got {_show(rec.mass_kg)}")


def recording_to_dict(rec: Recording) -> dict[str, Any]:
    """The JSON document of a recording (NaN voltages become null)."""

    def rows(arr: np.ndarray | None, as_int: bool = False) -> Any:
        if arr is None:
            return None
        if as_int:
            return np.asarray(arr).astype(int).tolist()
        return [[None if math.isnan(x) else float(x) for x in row] for row in np.atleast_2d(arr)]

    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "robot": rec.robot,
        "kind": rec.kind,
        "servo_ids": list(rec.servo_ids),
        "sampled_ids": list(rec.sampled_ids),
        "goal_t_s": [float(x) for x in rec.goal_t_s],
        "goal_ticks": rows(rec.goal_ticks, True),
        "goal_slope": [int(x) for x in rec.goal_slope],
        "sample_t_s": rows(rec.sample_t_s),
        "position_ticks": rows(rec.position_ticks, True),
        "speed": rows(rec.speed, True),
        "load": rows(rec.load, True),
        "voltage_v": rows(rec.voltage_v),
        "mass_kg": rec.mass_kg,
        "calibration": dict(rec.calibration),
        "settings": dict(rec.settings),
    }


_KEYS = {
    "format", "format_version", "robot", "kind", "servo_ids", "sampled_ids", "goal_t_s",
    "goal_ticks", "goal_slope", "sample_t_s", "position_ticks", "speed", "load",
    "voltage_v", "mass_kg", "calibration", "settings",
}  # fmt: skip


def recording_from_dict(doc: Any) -> Recording:
    """Validate a recording document; RecordingError (one line) if it cannot be used.

    Every number is bounded before it is used: times 0..MAX_TIME_S, ticks 0..TICKS_MAX,
    speed and load within SIGNED_MAX, voltage 0..VOLTAGE_MAX_V, the mass within
    MASS_RANGE_KG, and those of ``calibration`` and ``settings`` within MAX_NUMBER.
    """
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise RecordingError(f"recording: not an evogait recording (format {FORMAT!r} expected)")
    version = doc.get("format_version")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise _fail("format_version", f"{_show(version)} is not {FORMAT_VERSION}")
    unknown = set(doc) - _KEYS
    if unknown:
        raise _fail(_show(sorted(unknown)[0]), "unknown key")
    robot = doc.get("robot")
    if not isinstance(robot, str) or robot not in ROBOTS:
        raise _fail("robot", f"unknown robot {_show(robot)}")
    kind = doc.get("kind")
    if not isinstance(kind, str) or kind not in KINDS:
        raise _fail("kind", f"must be one of {', '.join(KINDS)}, got {_show(kind)}")
    servo_ids = _ids(doc.get("servo_ids"), "servo_ids", robot)
    sampled_ids = _ids(doc.get("sampled_ids"), "sampled_ids", robot)
    times = {"bounds": (0.0, MAX_TIME_S), "what": f"times 0..{MAX_TIME_S:g} s"}
    goal_t = _array(doc.get("goal_t_s"), "goal_t_s", (None,), **times)
    sample_t = _array(doc.get("sample_t_s"), "sample_t_s", (None, len(sampled_ids)), **times)
    if goal_t is None or sample_t is None:
        raise _fail("goal_t_s", "goal_t_s and sample_t_s are required")
    g, s, k = goal_t.shape[0], sample_t.shape[0], len(sampled_ids)
    ticks = {"bounds": (0, TICKS_MAX), "what": f"whole ticks 0..{TICKS_MAX}"}
    goal_ticks = _array(doc.get("goal_ticks"), "goal_ticks", (g, len(servo_ids)), **ticks)
    slope = _array(
        doc.get("goal_slope"),
        "goal_slope",
        (g,),
        (min(SLOPES), max(SLOPES)),
        what=f"one AX-12 slope ({', '.join(map(str, SLOPES))}) per goal row",
    )
    position = _array(doc.get("position_ticks"), "position_ticks", (s, k), **ticks)
    if goal_ticks is None or slope is None or position is None:
        raise _fail("goal_ticks", "goal_ticks, goal_slope and position_ticks are required")
    mass = doc.get("mass_kg")
    if mass is not None:
        lo, hi = MASS_RANGE_KG
        if not _is_number(mass):
            raise _fail("mass_kg", "must be a number or null")
        if not lo <= mass <= hi:  # exact for any int, NaN fails
            raise _fail("mass_kg", f"must be {lo:g}..{hi:g} kg, got {_show(mass)}")
    for key in ("calibration", "settings"):
        _check_free_form(doc.get(key, {}), key)
    signed = {"bounds": (-SIGNED_MAX, SIGNED_MAX), "what": f"whole register units +-{SIGNED_MAX}"}
    return Recording(
        robot=robot,
        kind=kind,
        servo_ids=servo_ids,
        sampled_ids=sampled_ids,
        goal_t_s=goal_t,
        goal_ticks=_int_or_none(goal_ticks, "goal_ticks"),
        goal_slope=_int_or_none(slope, "goal_slope"),
        sample_t_s=sample_t,
        position_ticks=_int_or_none(position, "position_ticks"),
        speed=_int_or_none(_array(doc.get("speed"), "speed", (s, k), **signed), "speed"),
        load=_int_or_none(_array(doc.get("load"), "load", (s, k), **signed), "load"),
        voltage_v=_array(
            doc.get("voltage_v"),
            "voltage_v",
            (s, k),
            (0.0, VOLTAGE_MAX_V),
            nullable=True,
            what=f"0..{VOLTAGE_MAX_V:g} V or null",
        ),
        mass_kg=None if mass is None else float(mass),
        calibration=doc.get("calibration", {}),
        settings=doc.get("settings", {}),
    )


def _int_or_none(arr: np.ndarray | None, name: str = "") -> np.ndarray | None:
    """Whole numbers as ints (refused, one line, if any is fractional)."""
    if arr is None:
        return None
    if (arr != np.round(arr)).any():
        raise _fail(name, "must be whole numbers (ticks, register units)")
    return arr.astype(int)


def save_recording(rec: Recording, path: str | Path) -> Path:
    """Write a recording atomically (a crash leaves the old file or none)."""
    text = json.dumps(recording_to_dict(rec), allow_nan=False, separators=(",", ":"))
    return atomic_write_text(Path(path), text + "\n")


def load_recording(path: str | Path) -> Recording:
    """Read and validate a recording file; RecordingError (one line) if it cannot be used."""
    p = Path(path)
    doc = load_json(p, "recording", MAX_RECORDING_BYTES, RecordingError)  # the bounded reader
    try:
        return recording_from_dict(doc)
    except RecordingError as exc:
        raise RecordingError(f"{p}: {exc}") from None
