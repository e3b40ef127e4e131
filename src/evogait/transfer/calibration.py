"""Per-robot calibration: simulated joint angles <-> AX-12 ticks, joint limits, speed cap.

A calibration belongs to one robot of ``evogait.robot.ROBOTS`` (``robot``, default
``bioloid-a``): its servo IDs, joint names and default ticks come from that robot's
``RobotSpec``, and a gait of another robot is refused with it. Values are per servo in
the spec's ``servo_ids`` order. The simulator's joint angle of servo ID i is
``(ticks - zero_ticks[i]) * 300/1023 deg`` with sign +1 for every ID, because the
simulated joint axes already carry the fact sheet's signs (``reference/bioloid.md``
section 1). A real robot may differ: a horn mounted one spline off, or a servo mounted
the other way round. The calibration file corrects that per ID:

    robot_ticks = offset[i] + sign[i] * joint_rad / RAD_PER_TICK

Defaults (used for every ID and field the file leaves out): sign +1, offset = the
robot's ``zero_ticks`` (Type A: 512, 358/666 for the hip-yaw servos 7/8), and limits =
the range the Robotis Type A motions use ("all motions" columns of fact sheet
section 4) widened by 20 ticks (about 6 degrees) on each side and cut to the robot's
tick limits (0..1023), for every robot with the Type A's servos; a robot with other
servos defaults to its whole tick limits.
Speeds are AX-12 moving-speed units (about 0.111 rpm each, fact sheet section 5): the
default speed cap 400 (about 44 rpm, 4.65 rad/s, 266 deg/s; ``DEFAULT_SPEED_CAP``) lets
the stock Type A walks play as Robotis wrote them (their loops ask up to 342-345 units)
and stays below the AX-12's no-load speed (about 490 units at 11.1 V, 440 at a sagging
9.9 V; fact sheet section 12). The ramp to the first pose runs at 60 (about 7 rpm, 40
deg/s). 0 ("no speed control", the register's factory default) is never sent to a
servo. A robot that should move slower or faster sets ``speed_cap`` in its file.

File format (JSON; every key but ``format`` optional; no ``robot`` means bioloid-a)::

    {
      "format": "evogait-calibration", "format_version": 1, "robot": "bioloid-a",
      "speed_cap": 400, "ramp_speed": 60,
      "servos": {"13": {"sign": 1, "offset": 515, "min": 8, "max": 544}}
    }
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evogait.atomic import write_text_atomic
from evogait.checks import short_repr
from evogait.robot import DEFAULT_ROBOT, get_robot
from evogait.robot.registry import UnknownRobotError
from evogait.robot.spec import RobotSpec
from evogait.transfer.errors import CalibrationError
from evogait.units import RAD_PER_TICK, TICKS_MAX
from evogait.userfile import load_json, shown

FORMAT = "evogait-calibration"
FORMAT_VERSION = 1
MAX_CALIBRATION_BYTES = 1024 * 1024
"""Largest calibration file read (a full one is about 3 kB)."""
_SERVO_KEY = re.compile(r"[0-9]{1,4}")

# Fact sheet section 4, "all motions" columns (raw ticks, IDs 1..18) of the Robotis
# motions of ENVELOPE_ROBOT; they apply to every robot with its servos.
ENVELOPE_ROBOT = "bioloid-a"
MOTION_ENVELOPE_TICKS: tuple[tuple[int, int], ...] = (
    (0, 833), (190, 1023), (145, 770), (253, 898), (155, 691), (356, 868),
    (280, 421), (602, 743), (248, 541), (482, 775), (49, 611), (412, 968),
    (28, 524), (499, 1015), (422, 850), (181, 601), (294, 572), (444, 729),
)  # fmt: skip
LIMIT_MARGIN_TICKS = 20
DEFAULT_SPEED_CAP = 400
"""Highest moving speed sent where no calibration file says otherwise, in AX-12 units:
about 44 rpm, 4.65 rad/s. The evidence (fact sheet section 12): the stock Type A forward
and backward loops ask up to 342-345 units (their keyframes as RoboPlus plays them 342,
sampled every 24 ms 345: measured from the imported pages 36-39 and 48-51), so 400 plays
them unchanged with a margin of about 16 %; the AX-12's no-load speed, 59 rpm at 12 V,
is about 490 units at the Type A's 11.1 V and 440 at 9.9 V if it scales with the supply,
so 400 stays below it even on a sagging battery; the register's own default is 0 (no
limit), never sent. Every path that sends or writes motion (play, drive, record, export,
the CM-530 and .mtn writers, ``[search.period] speed_cap``, steering timelines) reads
this one value. A run keeps the cap it evolved with (its config.json holds it), and the
experiment configs of the built-in gaits set the 300 they were made with."""
DEFAULT_RAMP_SPEED = 60
SPEED_MAX = 1023
# One moving-speed unit is 0.111 rpm = 0.666 deg/s = 2.271 ticks/s (fact sheet section 5).
TICKS_PER_S_PER_SPEED_UNIT = 0.111 * 6.0 / (300.0 / TICKS_MAX)


def default_limits(robot: RobotSpec | None = None) -> tuple[tuple[int, int], ...]:
    """Default (min, max) ticks per servo of ``robot`` (None: the default robot).

    The Robotis motion envelope +- 20 ticks, cut to the tick limits, for a robot with
    the Type A's servos (IDs, names, zero ticks, limits); else the robot's tick limits.
    """
    robot = robot or get_robot(DEFAULT_ROBOT)
    if not robot.shares_servos(get_robot(ENVELOPE_ROBOT)):
        return robot.tick_limits
    return tuple(
        (max(low, lo - LIMIT_MARGIN_TICKS), min(high, hi + LIMIT_MARGIN_TICKS))
        for (lo, hi), (low, high) in zip(MOTION_ENVELOPE_TICKS, robot.tick_limits, strict=True)
    )


@dataclass(frozen=True)
class Calibration:
    """Mapping of simulated joint angles to one robot's servo ticks, plus safety limits.

    Per-servo fields left empty take the robot's defaults (module docstring).

    Example:
      >>> cal = Calibration()  # the default robot, bioloid-a
      >>> cal.to_ticks(np.zeros(18))[[0, 6, 7]].tolist()  # reference pose
      [512.0, 358.0, 666.0]
      >>> cal.limits_of(13)
      (8, 544)
    """

    robot: str = DEFAULT_ROBOT
    """Name of the robot (``evogait.robot.ROBOTS``) this calibration belongs to."""
    sign: tuple[int, ...] = ()
    """Per servo (``servo_ids`` order): +1 or -1, direction of the robot's ticks vs the
    sim's; empty = +1 everywhere."""
    offset: tuple[float, ...] = ()
    """Per servo: robot ticks at simulated joint angle 0 (the reference pose); empty =
    the robot's zero ticks."""
    lower: tuple[int, ...] = ()
    """Per servo: lowest tick value ever sent (inclusive, >= the tick limit); empty =
    default_limits."""
    upper: tuple[int, ...] = ()
    """Per servo: highest tick value ever sent (inclusive, <= the tick limit); empty =
    default_limits."""
    speed_cap: int = DEFAULT_SPEED_CAP
    """Highest moving speed ever sent (AX-12 units, 1..1023)."""
    ramp_speed: int = DEFAULT_RAMP_SPEED
    """Moving speed of the slow move to the gait's first pose (1..speed_cap)."""
    source: str = field(default="defaults", compare=False)
    """Where the calibration came from (file path or "defaults"), for messages."""

    def __post_init__(self) -> None:
        try:
            spec = get_robot(self.robot)
        except UnknownRobotError as error:
            raise CalibrationError(f"{self.source}: {error}") from None
        limits = default_limits(spec)
        defaults = {
            "sign": (1,) * spec.num_servos,
            "offset": tuple(float(v) for v in spec.zero_ticks),
            "lower": tuple(lo for lo, _ in limits),
            "upper": tuple(hi for _, hi in limits),
        }
        for name, default in defaults.items():
            if not getattr(self, name):
                object.__setattr__(self, name, default)
            if len(getattr(self, name)) != spec.num_servos:
                raise CalibrationError(f"{self.source}: {name} needs {spec.num_servos} values")
        for i, servo_id in enumerate(spec.servo_ids):
            if self.sign[i] not in (1, -1):
                raise CalibrationError(
                    f"{self.source}: servo {servo_id} sign must be 1 or -1, got {self.sign[i]}"
                )
            low, high = spec.tick_limits[i]
            if not low <= self.lower[i] <= self.upper[i] <= high:
                raise CalibrationError(
                    f"{self.source}: servo {servo_id} limits {self.lower[i]}..{self.upper[i]} "
                    f"must satisfy {low} <= min <= max <= {high}"
                )
        if not 1 <= self.speed_cap <= SPEED_MAX:
            raise CalibrationError(
                f"{self.source}: speed_cap must be in 1..{SPEED_MAX} (0 would mean "
                f"'no speed limit' on the AX-12), got {self.speed_cap}"
            )
        if not 1 <= self.ramp_speed <= self.speed_cap:
            raise CalibrationError(
                f"{self.source}: ramp_speed must be in 1..speed_cap ({self.speed_cap}), "
                f"got {self.ramp_speed}"
            )

    @property
    def spec(self) -> RobotSpec:
        """The spec of the calibration's robot."""
        return get_robot(self.robot)

    def check_robot(self, robot: RobotSpec, whose: str = "the gait's robot") -> None:
        """Refuse (one line) to use this calibration for another robot than its own.

        Args:
          robot: the robot it is about to be used for.
          whose: where that robot comes from, for the message.
        """
        if robot.name != self.robot:
            raise CalibrationError(
                f"{self.source} is a calibration of robot {self.robot}, not of {robot.name} "
                f"({whose}): use a calibration of {robot.name}"
            )

    # ---------------------------------------------------------------- mapping
    def to_ticks(self, joint_rad: np.ndarray) -> np.ndarray:
        """Simulated joint angles -> robot ticks (fractional, not clamped).

        Args:
          joint_rad: (..., num_servos) joint angles in rad, the robot's servo order.

        Returns:
          (..., num_servos) tick values.
        """
        sign = np.asarray(self.sign, dtype=float)
        return np.asarray(self.offset) + sign * np.asarray(joint_rad, dtype=float) / RAD_PER_TICK

    def to_rad(self, ticks: np.ndarray) -> np.ndarray:
        """Robot ticks -> simulated joint angles in rad; inverse of to_ticks.

        Args:
          ticks: (..., num_servos) tick values, the robot's servo order.

        Returns:
          (..., num_servos) joint angles in rad.
        """
        sign = np.asarray(self.sign, dtype=float)
        return sign * (np.asarray(ticks, dtype=float) - np.asarray(self.offset)) * RAD_PER_TICK

    def limits_of(self, servo_id: int) -> tuple[int, int]:
        """(min, max) ticks of one servo ID."""
        (i,) = self.spec.index([servo_id])
        return self.lower[i], self.upper[i]

    def clamp(self, ticks: np.ndarray) -> np.ndarray:
        """Clip (..., num_servos) ticks into the per-servo limits."""
        return np.clip(ticks, np.asarray(self.lower), np.asarray(self.upper))

    # ------------------------------------------------------------- file format
    def to_dict(self) -> dict[str, Any]:
        """The JSON document of this calibration (its robot and every servo written out)."""
        spec = self.spec
        servos = {
            str(servo_id): {
                "name": spec.joint_names[i],
                "sign": self.sign[i],
                "offset": self.offset[i],
                "min": self.lower[i],
                "max": self.upper[i],
            }
            for i, servo_id in enumerate(spec.servo_ids)
        }
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "robot": self.robot,
            "speed_cap": self.speed_cap,
            "ramp_speed": self.ramp_speed,
            "servos": servos,
        }


SERVO_KEYS = ("name", "sign", "offset", "min", "max")


def calibration_from_dict(
    document: Any,
    source: str = "calibration",
    robot: RobotSpec | None = None,
    whose: str = "the gait's robot",
) -> Calibration:
    """Validate a calibration document; missing IDs and fields take the robot's defaults.

    Args:
      document: parsed JSON; its ``robot`` names the robot (none: bioloid-a).
      source: what to call it in error messages (usually the path).
      robot: the robot it is meant for; a document of another robot is refused.
      whose: where ``robot`` comes from, for that message.

    Returns:
      The calibration. Raises CalibrationError with one line naming the problem.
    """

    def fail(problem: str) -> CalibrationError:
        return CalibrationError(f"{source}: {problem}")

    if not isinstance(document, dict):
        raise fail(f"expected a JSON object, got {type(document).__name__}")
    extra = sorted(
        set(document) - {"format", "format_version", "robot", "speed_cap", "ramp_speed", "servos"}
    )
    if extra:
        raise fail(f"unknown key(s) {extra}")
    if document.get("format") != FORMAT:
        raise fail(f"format is {short_repr(document.get('format'))}, expected {FORMAT!r}")
    if document.get("format_version", FORMAT_VERSION) != FORMAT_VERSION:
        raise fail(f"unsupported format_version {short_repr(document['format_version'])}")
    base = Calibration(robot=document.get("robot", DEFAULT_ROBOT), source=source)
    if robot is not None:
        base.check_robot(robot, whose)
    spec = base.spec
    sign, offset = list(base.sign), list(base.offset)
    lower, upper = list(base.lower), list(base.upper)
    servos = document.get("servos", {})
    if not isinstance(servos, dict):
        raise fail("servos must be an object keyed by servo ID")
    for key, entry in servos.items():
        # ASCII digits only: isdigit() is also true of '²' and '٣', which int() refuses
        # or reads; and few of them (int() refuses more than 4300).
        if not (isinstance(key, str) and _SERVO_KEY.fullmatch(key) and spec.has_servo(int(key))):
            raise fail(
                f"servos key {short_repr(key)} is not a servo ID {spec.id_text} of {spec.name}"
            )
        if not isinstance(entry, dict):
            raise fail(f"servos[{key}] must be an object")
        unknown = sorted(set(entry) - set(SERVO_KEYS))
        if unknown:
            raise fail(f"servos[{key}] has unknown key(s) {unknown}")
        (i,) = spec.index([int(key)])
        if "sign" in entry:
            sign[i] = _integer(entry["sign"], f"servos[{key}].sign", fail)
        if "offset" in entry:
            offset[i] = _number(entry["offset"], f"servos[{key}].offset", fail)
        if "min" in entry:
            lower[i] = _integer(entry["min"], f"servos[{key}].min", fail)
        if "max" in entry:
            upper[i] = _integer(entry["max"], f"servos[{key}].max", fail)
    speed_cap = _integer(document.get("speed_cap", base.speed_cap), "speed_cap", fail)
    ramp_speed = _integer(
        document.get("ramp_speed", min(base.ramp_speed, speed_cap)), "ramp_speed", fail
    )
    return Calibration(
        robot=base.robot,
        sign=tuple(sign),
        offset=tuple(offset),
        lower=tuple(lower),
        upper=tuple(upper),
        speed_cap=speed_cap,
        ramp_speed=ramp_speed,
        source=source,
    )


def load_calibration(
    path: str | os.PathLike[str] | None,
    robot: RobotSpec | None = None,
    whose: str = "the gait's robot",
) -> Calibration:
    """Read a calibration file, or the robot's defaults when ``path`` is None.

    Args:
      path: JSON calibration file, or None.
      robot: the robot it is for (the gait's, or ``--robot``); None = the default robot
        for the defaults and whichever robot the file names. A file of another robot
        is refused.
      whose: where ``robot`` comes from, for that message.

    Returns:
      The calibration. Raises CalibrationError naming the file and the problem.
    """
    if path is None:
        return Calibration(robot=(robot or get_robot(DEFAULT_ROBOT)).name)
    path = Path(path)
    # The one bounded reader: regular file, size, depth, UTF-8, numbers (one line each).
    document = load_json(path, "calibration file", MAX_CALIBRATION_BYTES, CalibrationError)
    return calibration_from_dict(document, source=shown(path), robot=robot, whose=whose)


def save_calibration(
    calibration: Calibration, path: str | os.PathLike[str], force: bool = False
) -> Path:
    """Write a calibration file atomically (refuses to overwrite without ``force``)."""
    text = json.dumps(calibration.to_dict(), indent=2) + "\n"
    return write_text_atomic(path, text, force=force)


def calibration_from_reference_pose(
    ticks: np.ndarray, base: Calibration | None = None, source: str = "reference pose"
) -> Calibration:
    """A calibration whose offsets are the ticks read with the robot in the reference pose.

    The reference pose is the simulator's joint-angle zero (legs straight and vertical,
    arms straight out sideways). Limits move with the offsets and stay in the tick limits.

    Args:
      ticks: (num_servos,) present positions read in the reference pose, servo order.
      base: calibration supplying the robot, signs, limits and speeds (the default
        robot's defaults if None).
      source: name for messages.

    Returns:
      The new calibration.
    """
    base = base or Calibration()
    ticks = np.asarray(ticks, dtype=float)
    shift = np.rint(ticks - np.asarray(base.offset)).astype(int)
    low, high = base.spec.tick_limits_array.T
    lower = np.clip(np.asarray(base.lower) + shift, low, high)
    upper = np.clip(np.asarray(base.upper) + shift, low, high)
    return Calibration(
        robot=base.robot,
        sign=base.sign,
        offset=tuple(float(v) for v in ticks),
        lower=tuple(int(v) for v in lower),
        upper=tuple(int(v) for v in upper),
        speed_cap=base.speed_cap,
        ramp_speed=base.ramp_speed,
        source=source,
    )


OFFSET_WARN_TICKS = 100  # about 29 degrees: more than a horn one spline off


def reference_pose_warnings(ticks: np.ndarray, base: Calibration | None = None) -> list[str]:
    """Lines describing implausible readings of the reference pose (for warnings).

    A servo reading exactly 0 or 1023 sits at an end of its range (or its reading is
    garbage), which the reference pose never asks for; an offset more than
    OFFSET_WARN_TICKS from the base calibration's means a servo mounted wrongly, a
    wrong ID or a robot not in the reference pose.

    Args:
      ticks: (num_servos,) present positions, servo order; negative = no answer (ignored).
      base: the calibration the new offsets replace (defaults if None).

    Returns:
      Zero, one or two lines.
    """
    base = base or Calibration()
    servo_ids = base.spec.servo_ids
    ticks = np.asarray(ticks, dtype=float)
    answered = ticks >= 0
    lines = []
    at_end = [sid for i, sid in enumerate(servo_ids) if answered[i] and ticks[i] in (0, TICKS_MAX)]
    if at_end and len(at_end) == int(answered.sum()):
        return [
            f"every servo reads 0 or {TICKS_MAX} (the ends of the range): these readings are "
            "not a reference pose; check the robot and the bus before using the calibration"
        ]
    if at_end:
        lines.append(
            f"servo(s) {', '.join(map(str, at_end))} read 0 or {TICKS_MAX} (an end of the "
            "range), implausible in the reference pose"
        )
    shift = ticks - np.asarray(base.offset)
    far = [
        f"{sid} ({shift[i]:+.0f})"
        for i, sid in enumerate(servo_ids)
        if answered[i] and abs(shift[i]) > OFFSET_WARN_TICKS
    ]
    if far:
        lines.append(
            f"offset(s) of servo(s) {', '.join(far)} ticks are more than {OFFSET_WARN_TICKS} "
            f"ticks from {base.source}: is the robot in the reference pose, every horn and ID "
            "right?"
        )
    return lines


def _number(value: Any, what: str, fail: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise fail(f"{what} must be a finite number, got {short_repr(value)}")
    return float(value)


def _integer(value: Any, what: str, fail: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise fail(f"{what} must be an integer, got {short_repr(value)}")
    return int(value)


def describe_servo(servo_id: int, robot: RobotSpec) -> str:
    """'servo 13 (r_knee)': the ID and its joint name in ``robot`` ('servo 30' if none)."""
    if not robot.has_servo(servo_id):
        return f"servo {servo_id}"
    (i,) = robot.index([servo_id])
    return f"servo {servo_id} ({robot.joint_names[i]})"
