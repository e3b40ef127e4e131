"""Robot files: a registry robot with identified parameters (``--robot ROBOT.toml``).

``evogait identify`` fits simulator parameters to a recording of the real robot and
writes one; every command that takes ``--robot`` reads it. Layout (TOML):

    robot = "bioloid-a"          # the base robot, a key of evogait.robot.ROBOTS
    name = "my-bioloid"          # optional label
    [servo]                      # ServoParams fields to override
    stiffness_scale = 0.92
    latency_s = 0.031
    [body]                       # RobotParams fields to override
    torso_com_offset_m = [0.004, -0.001, 0.0]
    floor_friction = 0.7
    [uncertainty]                # optional: one standard deviation of identified values
    joint_latencies_s = [[13, 0.0011], [14, 0.0009]]
    [made_by]                    # free-form provenance, kept, never interpreted

``[servo]`` takes any ``ServoParams`` field but ``moving_speed`` (a setting of each
command, ``--moving-speed``); ``[body]`` any ``RobotParams`` field but ``mass_kg``
(``--mass`` and the stages), ``name`` (``robot``), ``servo``, ``sim_dt`` (a run
setting), ``disturbance`` (a test condition, not the robot) and ``on_stand`` (the
identification stand, which ``evogait identify`` sets for its step tests). Each value is
checked for its field's type, finite, within ``BOUNDS``, and by building the parameters
(``joint_slopes``: each servo ID of the robot, once). ``[uncertainty]`` (written by
``evogait identify --per-servo``, read by ``evogait adapt``) gives one standard deviation
of identified ``[servo]`` values: a per-servo table as (servo ID, sd) pairs, a
whole-robot field as one number, each sd finite and >= 0, each key a ``[servo]`` field
the file sets. ``[made_by]`` holds TOML values
only, finite, at most MAX_MADE_BY_DEPTH tables/arrays deep, strings of at most
MAX_TEXT_CHARS, and the whole file written back fits MAX_ROBOT_FILE_BYTES: what one
command reads, every command reads, and a run's copy (robot.toml) reads back the same.
A run keeps the overrides themselves in its config.json (``[simulation] model``,
``RobotModel``), so a run directory never depends on the file.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from typing import Any

from pydantic import (
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from evogait.checks import short_repr
from evogait.errors import InputError
from evogait.robot import DEFAULT_ROBOT, ROBOTS
from evogait.robot.params import SERVO_MODELS, RobotParams, ServoParams
from evogait.section import Section

__all__ = [
    "BOUNDS",
    "MAX_MADE_BY_DEPTH",
    "MAX_ROBOT_FILE_BYTES",
    "MAX_TEXT_CHARS",
    "Overrides",
    "RobotFile",
    "RobotFileError",
    "RobotModel",
    "check_table",
    "check_uncertainty",
    "dumps_robot_file",
    "load_robot_file",
    "parse_robot_file",
    "save_robot_file",
]

MAX_ROBOT_FILE_BYTES = 1_000_000
"""Largest robot file read: a few hundred bytes of parameters plus provenance."""
NOT_SERVO = frozenset({"moving_speed"})
"""ServoParams fields a robot file may not set (a per-command setting)."""
NOT_BODY = frozenset({"mass_kg", "name", "servo", "sim_dt", "disturbance", "on_stand"})
"""RobotParams fields a robot file may not set."""
MAX_MADE_BY_DEPTH = 16
"""Deepest nesting of tables and arrays in ``[made_by]`` (identify writes 2)."""
MAX_TEXT_CHARS = 65_536
"""Longest string (or key) in ``[made_by]``: a command line naming many recordings."""
_INT64 = (-(2**63), 2**63 - 1)
"""The integers TOML holds."""
_WHY = {
    "on_stand": "the identification stand (torso held in the air) is for evogait "
    "identify's step tests only",
}
"""Why a robot file may not set a field, where the field's name does not say."""

BOUNDS: Mapping[str, Mapping[str, tuple[float, float] | None]] = {
    "servo": {
        "stall_torque_nm": (0.01, 20.0),
        "no_load_speed_rad_s": (0.1, 100.0),
        "supply_voltage_v": (1.0, 20.0),
        "compliance_slope": None,  # ServoParams checks it against the measured slopes
        "joint_slopes": (1, 253),  # servo IDs and slopes; ServoParams checks the slopes
        "stiffness_scale": (0.01, 100.0),
        "compliance_margin": (0, 255),
        "punch": (0, 1023),
        "control_period_s": (0.0, 1.0),
        "latency_s": (0.0, 0.5),
        "quantise_goals": None,
        "backlash_rad": (0.0, 0.2),
        "armature_kgm2": (0.0, 1.0),
        "frictionloss_nm": (0.0, 10.0),
    },
    "body": {
        "floor_friction": (0.01, 10.0),
        "shin_length_m": (0.01, 0.5),
        "foot_x_offset_m": (-0.1, 0.1),
        "torso_com_offset_m": (-0.1, 0.1),
        "floor_tilt_rad": (-0.5, 0.5),
    },
}
"""Sane range of each overridable field, per element for a list. A field added to
ServoParams/RobotParams later and not listed here: 0.01..100 if its name ends in
``_scale``, else any finite value of its type (its dataclass still checks it)."""
SCALE_BOUNDS = (0.01, 100.0)

_CLASSES = {"servo": ServoParams, "body": RobotParams}
_EXCLUDED = {"servo": NOT_SERVO, "body": NOT_BODY}


class RobotFileError(InputError, ValueError):
    """A robot file or model table that cannot be used; one line naming the key."""


@cache
def _adapter(table: str, key: str) -> TypeAdapter | None:
    """Strict, finite validator of field ``key`` of ``table``'s dataclass; None: not one."""
    cls = _CLASSES[table]
    if key in _EXCLUDED[table] or key not in {f.name for f in dataclasses.fields(cls)}:
        return None
    hint = typing.get_type_hints(cls)[key]
    return TypeAdapter(hint, config=ConfigDict(strict=True, allow_inf_nan=False))


def _tuples(value: Any) -> Any:
    """Lists (TOML arrays, JSON) as tuples, the dataclasses' own sequence type."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list | tuple) else value


def _numbers(value: Any) -> list[float]:
    if isinstance(value, tuple):
        return [x for v in value for x in _numbers(v)]
    return [value] if isinstance(value, int | float) and not isinstance(value, bool) else []


def check_table(table: str, data: Any, robot: str = DEFAULT_ROBOT) -> dict[str, Any]:
    """Validated overrides of ``table`` ('servo' or 'body'); ValueError (one line) else.

    Args:
      table: 'servo' or 'body'.
      data: the table as read.
      robot: the robot they override (its servo IDs); a key of ``ROBOTS``.

    Returns:
      {field: value} with lists as tuples, each value of its field's type and bounds,
      and the whole table accepted by its dataclass (on the default servo / robot).
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"must be a table, got {type(data).__name__}")
    out = {}
    for key, raw in data.items():
        adapter = _adapter(table, str(key))
        if adapter is None:
            if key in _WHY:
                raise ValueError(f"{key}: not set by a robot file: {_WHY[key]}")
            why = " (not set by a robot file)" if key in _EXCLUDED[table] else ""
            raise ValueError(f"{_part(key)}: unknown {table} field{why}")
        try:
            value = adapter.validate_python(_tuples(raw))
        except ValidationError as exc:
            msg = exc.errors(include_url=False)[0]["msg"]
            raise ValueError(f"{key}: {msg}, got {short_repr(raw)}") from None
        bounds = BOUNDS[table].get(key, SCALE_BOUNDS if key.endswith("_scale") else None)
        for x in _numbers(value):
            if not math.isfinite(x):
                raise ValueError(f"{key}: must be finite, got {short_repr(raw)}")
            if bounds is not None and not bounds[0] <= x <= bounds[1]:
                raise ValueError(
                    f"{key}: must be {bounds[0]:g}..{bounds[1]:g}, got {short_repr(raw)}"
                )
        out[str(key)] = value
    try:
        if table == "servo":  # on a robot: joint_slopes names its servo IDs
            RobotParams(name=robot, servo=replace(ServoParams(), **out))
        else:
            RobotParams(name=robot, **out)
    except (ValueError, TypeError) as exc:
        raise ValueError(str(exc).replace("\n", " ")) from None
    return out


def _check_made_by(data: Any) -> Any:
    """``data`` if it is TOML provenance (module docstring); ValueError naming the key else.

    An explicit stack, so a nesting of any depth is refused without recursing into it.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"must be a table, got {type(data).__name__}")
    stack: list[tuple[str, Any, int]] = [("", data, 0)]
    while stack:
        where, value, depth = stack.pop()
        name = where or "made_by"
        if isinstance(value, Mapping | list | tuple):
            if depth > MAX_MADE_BY_DEPTH:
                raise ValueError(f"{name}: nested deeper than {MAX_MADE_BY_DEPTH} tables/arrays")
            if isinstance(value, Mapping):
                for key in value:
                    if not isinstance(key, str) or len(key) > MAX_TEXT_CHARS:
                        raise ValueError(f"{name}: key {short_repr(key)} is not a short string")
                items = [
                    (f"{where}.{_part(k)}" if where else _part(k), v) for k, v in value.items()
                ]
            else:
                items = [(f"{name}[{i}]", v) for i, v in enumerate(value)]
            stack += [(w, v, depth + 1) for w, v in reversed(items)]  # in document order
        elif isinstance(value, str):
            if len(value) > MAX_TEXT_CHARS:
                why = f"a string of {len(value)} characters; at most {MAX_TEXT_CHARS}"
                raise ValueError(f"{name}: {why}")
        elif isinstance(value, bool | _dt.datetime | _dt.date | _dt.time):
            pass
        elif isinstance(value, int):
            if not _INT64[0] <= value <= _INT64[1]:
                raise ValueError(f"{name}: integer {short_repr(value)} is outside 64 bits")
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be finite, got {value!r}")
        else:
            raise ValueError(f"{name}: a {type(value).__name__} is not a TOML value")
    return data


@dataclass(frozen=True)
class Overrides:
    """Identified parameters as plain, hashable, picklable data (``EvalSpec.model``)."""

    servo: tuple[tuple[str, Any], ...] = ()
    """(ServoParams field, value) pairs, applied to the run's servo model."""
    body: tuple[tuple[str, Any], ...] = ()
    """(RobotParams field, value) pairs."""

    def apply(self, params: RobotParams) -> RobotParams:
        """``params`` with these overrides (its servo's fields, then the body's)."""
        if not self.servo and not self.body:
            return params
        servo = replace(params.servo, **dict(self.servo))
        return replace(params, servo=servo, **dict(self.body))


class RobotModel(Section):
    """Overrides of a robot's parameters: ``[simulation] model``, a robot file's tables.

    Empty (the default) is the plain registry robot.
    """

    servo: dict[str, Any] = {}
    """ServoParams fields to override (robot/file.py BOUNDS), e.g. {'latency_s': 0.03}."""
    body: dict[str, Any] = {}
    """RobotParams fields to override, e.g. {'floor_friction': 0.7}."""

    @field_validator("servo", "body", mode="before")
    @classmethod
    def _check(cls, value: Any, info: Any) -> dict[str, Any]:
        return check_table(info.field_name, value)

    def __hash__(self) -> int:  # the tables are dicts: hash their frozen form
        return hash(self.overrides)

    @property
    def overrides(self) -> Overrides:
        """The overrides as hashable data, keys sorted."""
        return Overrides(tuple(sorted(self.servo.items())), tuple(sorted(self.body.items())))

    @property
    def empty(self) -> bool:
        return not self.servo and not self.body


def check_uncertainty(data: Any) -> dict[str, Any]:
    """``[uncertainty]`` as {field: sd or ((servo ID, sd), ...)}; ValueError (one line)."""
    if not isinstance(data, Mapping):
        raise ValueError(f"must be a table, got {type(data).__name__}")
    out: dict[str, Any] = {}
    for key, raw in data.items():
        if _adapter("servo", str(key)) is None:
            raise ValueError(f"{_part(key)}: unknown servo field")
        value = _tuples(raw)
        if str(key).startswith("joint_"):
            ok = isinstance(value, tuple) and all(
                isinstance(p, tuple)
                and len(p) == 2
                and isinstance(p[0], int)
                and not isinstance(p[0], bool)
                for p in value
            )
            numbers = [p[1] for p in value] if ok else []
            ids = [p[0] for p in value] if ok else []
            if not ok or len(set(ids)) != len(ids):
                raise ValueError(f"{key}: must hold [servo ID, sd] pairs, each ID once")
        else:
            numbers = [value]
        for x in numbers:
            if (
                isinstance(x, bool)
                or not isinstance(x, int | float)
                or not math.isfinite(x)
                or x < 0
            ):
                raise ValueError(
                    f"{key}: a standard deviation must be finite and >= 0, got {short_repr(raw)}"
                )
        out[str(key)] = value
    return out


def _robot_name(value: Any) -> str:
    if value not in ROBOTS:
        raise ValueError(f"unknown robot; expected one of {', '.join(ROBOTS)}")
    return value


class RobotFile(RobotModel):
    """A robot file: the base robot, a label, its overrides, and their provenance."""

    robot: str
    """Base robot, a key of ``evogait.robot.ROBOTS``."""
    name: str | None = Field(default=None, min_length=1, max_length=200)
    """Optional label (e.g. 'my-bioloid')."""
    uncertainty: dict[str, Any] = {}
    """One standard deviation of identified ``[servo]`` values (module docstring)."""
    made_by: dict[str, Any] = {}
    """Free-form provenance (recordings, fit errors): kept, never interpreted."""

    @field_validator("robot")
    @classmethod
    def _known(cls, value: str) -> str:
        return _robot_name(value)

    @field_validator("made_by", mode="before")
    @classmethod
    def _provenance(cls, value: Any) -> Any:
        return _check_made_by(value)

    @field_validator("uncertainty", mode="before")
    @classmethod
    def _sds(cls, value: Any) -> dict[str, Any]:
        return check_uncertainty(value)

    @model_validator(mode="after")
    def _whole(self) -> RobotFile:
        for key, sd in self.uncertainty.items():
            if key not in self.servo:
                raise ValueError(f"uncertainty.{key}: the file sets no [servo] {key}")
            if isinstance(sd, tuple):
                ids = {i for i, _ in self.servo[key]}
                extra = [i for i, _ in sd if i not in ids]
                if extra:
                    raise ValueError(f"uncertainty.{key}: servo {extra[0]} has no [servo] value")
        if self.robot != DEFAULT_ROBOT and self.servo.get("joint_slopes"):
            check_table("servo", self.servo, self.robot)  # the IDs of this file's robot
        size = len(dumps_robot_file(self).encode())
        if size > MAX_ROBOT_FILE_BYTES:
            raise ValueError(
                f"made_by: the file written back would be {size} bytes; at most "
                f"{MAX_ROBOT_FILE_BYTES} are read"
            )
        return self

    @property
    def model(self) -> RobotModel:
        """The overrides alone (what a run's config.json records)."""
        return RobotModel(servo=self.servo, body=self.body)

    def params(
        self,
        mass_kg: float,
        sim_dt: float | None = None,
        moving_speed: int = 0,
        servo_model: str = "measured",
    ) -> RobotParams:
        """The identified robot at ``mass_kg``.

        Args:
          mass_kg: total mass in kg.
          sim_dt: physics step in s (None: RobotParams' default).
          moving_speed: AX-12 moving-speed register of every servo.
          servo_model: base servo, a key of ``SERVO_MODELS``; the file's [servo] then
            overrides its fields.
        """
        dt = {} if sim_dt is None else {"sim_dt": sim_dt}
        base = RobotParams(mass_kg=mass_kg, name=self.robot, servo=SERVO_MODELS[servo_model], **dt)
        params = self.model.overrides.apply(base)
        return replace(params, servo=replace(params.servo, moving_speed=moving_speed))


def _part(key: Any) -> str:
    """A key as a message names it: itself, or its start if it is long."""
    text = str(key)
    return text if len(text) <= 40 else short_repr(text)


def _one_line(exc: ValidationError, source: str) -> str:
    err = exc.errors(include_url=False)[0]
    loc = ".".join(_part(p) for p in err["loc"])
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif err["type"] not in ("missing",) and not isinstance(err.get("input"), Mapping):
        msg += f", got {short_repr(err.get('input'), 100)}"
    return (f"{source}: {loc}: {msg}" if loc else f"{source}: {msg}").replace("\n", " ")


def parse_robot_file(data: Any, source: str = "robot file") -> RobotFile:
    """Validate a parsed robot file; RobotFileError (one line naming the key) if invalid."""
    try:
        return RobotFile.model_validate(data)
    except ValidationError as exc:
        raise RobotFileError(_one_line(exc, source)) from None


def load_robot_file(path: str | Path) -> RobotFile:
    """Read a robot file (TOML, at most MAX_ROBOT_FILE_BYTES); RobotFileError else."""
    from evogait.userfile import load_toml

    p = Path(path)
    # made_by's own depth check names the key (MAX_MADE_BY_DEPTH), so the tables'
    # depth is left to it; brackets are bounded before parsing.
    data = load_toml(p, "robot file", MAX_ROBOT_FILE_BYTES, RobotFileError, check_tables=False)
    return parse_robot_file(data, str(p))


# --- writing: the few TOML forms a robot file holds -----------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _string(key)


def _string(text: str) -> str:
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise RobotFileError(f"{where}: cannot write a non-finite number")
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, _dt.datetime | _dt.date | _dt.time):
        return value.isoformat()
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    if isinstance(value, Mapping):
        items = (f"{_key(str(k))} = {_value(v, where)}" for k, v in value.items())
        return "{ " + ", ".join(items) + " }" if value else "{}"
    raise RobotFileError(f"{where}: cannot write a {type(value).__name__}")


def _table(lines: list[str], header: str, data: Mapping[str, Any]) -> None:
    """``[header]`` with its plain keys, then each sub-table as ``[header.key]``."""
    subs = {k: v for k, v in data.items() if isinstance(v, Mapping) and v}
    lines += ["", f"[{header}]"]
    for k, v in data.items():
        if k not in subs:
            lines.append(f"{_key(str(k))} = {_value(v, f'{header}.{k}')}")
    for k, v in subs.items():
        _table(lines, f"{header}.{_key(str(k))}", v)


def dumps_robot_file(rf: RobotFile) -> str:
    """The TOML text of a robot file (``tomllib`` reads it back as the same file)."""
    lines = [f"robot = {_string(rf.robot)}"]
    if rf.name is not None:
        lines.append(f"name = {_string(rf.name)}")
    for header in ("servo", "body", "uncertainty", "made_by"):
        if header != "uncertainty" or rf.uncertainty:
            _table(lines, header, getattr(rf, header))
    return "\n".join(lines) + "\n"


def save_robot_file(rf: RobotFile, path: str | Path) -> Path:
    """Write ``rf`` to ``path`` as TOML, atomically (a reader never sees half a file)."""
    from evogait.atomic import atomic_write_text

    return atomic_write_text(path, dumps_robot_file(rf))
