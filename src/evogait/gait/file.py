"""Gait files: a versioned JSON document per gait, validated on load and on save.

Format (``format_version`` 1)::

    {"format": "evogait-gait", "format_version": 1, "representation": "polynomial",
     "name": "original", "units": "ax12", "period_s": 11.782,
     "motor_ids": [9, ..., 18], "hold": {"1": 333.5, ...},
     "params": {...representation-specific, see Gait.to_params...},
     "meta": {...free-form...}}

``name`` and ``meta`` are optional; every other key is required and no others are
allowed. ``meta.robot``, when present, names the gait's robot (``evogait.robot.ROBOTS``;
absent = ``bioloid-a``, so older files load unchanged); saving writes it only for other
robots. ``meta.compliance``, when present, holds the gait's AX-12 compliance slopes as
``{"<servo ID>": slope}`` (``Gait.compliance``; absent = the simulator's default for
every servo); saving writes the gait's own and nothing else under that key. NaN and
Infinity are rejected anywhere, and every target must lie within the servo range (the
robot's tick limits, ticks 0..1023 on the Bioloids), checked on ``num_phases`` phases
for function gaits and on every timestamp for matrix gaits (NaN targets from
overflowing parameters included).
Files over ``MAX_FILE_BYTES``, nested deeper than ``MAX_DEPTH`` or holding more than
``MAX_NODES`` values are refused before any per-value work. Saving writes a temporary
file in the target folder and renames it over the target (``os.replace``), so a failed
save never leaves a partial file or clobbers the old one.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from evogait.atomic import atomic_write_text
from evogait.checks import short_repr
from evogait.errors import InputError
from evogait.gait.base import MAX_TIMESTAMPS, Gait
from evogait.gait.matrix import MatrixGait
from evogait.gait.representations import GAITS
from evogait.robot import DEFAULT_ROBOT, ROBOTS
from evogait.robot.spec import RobotSpec
from evogait.units import UNITS, from_rad, servo_range_rad, tick_limits
from evogait.userfile import load_json, shown
from evogait.userfile import read_text as read_text_file  # noqa: F401 - the old name

FORMAT = "evogait-gait"
FORMAT_VERSION = 1
REQUIRED_KEYS = (
    "format",
    "format_version",
    "representation",
    "units",
    "period_s",
    "motor_ids",
    "hold",
    "params",
)
OPTIONAL_KEYS = ("name", "meta")
# Phases sampled by the servo-range check of non-matrix gaits.
NUM_CHECK_PHASES = 512
MAX_FILE_BYTES = 8 * 1024 * 1024
"""Largest gait file read: the biggest gait (18 x MAX_TIMESTAMPS floats) is ~3.5 MB."""
MAX_DEPTH = 32
"""Deepest JSON nesting: a gait needs 4 (document, params, table, row); meta gets the rest."""
PARSE_DEPTH = 512
"""Deepest nesting parsed (below Python's recursion limit), so that ``_scan`` can name
the key nested deeper than MAX_DEPTH; deeper is refused before parsing."""
MAX_NODES = 2 * max(spec.num_servos for spec in ROBOTS.values()) * MAX_TIMESTAMPS
"""Most JSON values in one document: twice the numbers of the biggest gait."""


class GaitFileError(InputError, ValueError):
    """A gait file (or a gait about to be saved) is missing, malformed or invalid."""


def gait_to_dict(
    gait: Gait, name: str | None = None, meta: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The JSON document of a gait.

    Args:
      gait: any registered gait.
      name: optional human-readable name.
      meta: optional free-form JSON-serialisable metadata; its "robot" key is set to
        the gait's robot when that is not the default, its "compliance" key to the
        gait's compliance slopes (and dropped when the gait has none).

    Returns:
      dict in the gait-file format (not yet validated; see save_gait).
    """
    document: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "representation": type(gait).name,
    }
    if name is not None:
        document["name"] = name
    document.update(
        units=gait.units,
        period_s=gait.period_s,
        motor_ids=list(gait.motor_ids),
        hold={str(k): v for k, v in gait.hold.items()},
        params=gait.to_params(),
    )
    if gait.robot != DEFAULT_ROBOT:
        meta = {**(meta or {}), "robot": gait.robot}
    if gait.compliance is not None:
        meta = {**(meta or {}), "compliance": {str(k): v for k, v in gait.compliance.items()}}
    elif meta is not None and "compliance" in meta:  # the file's slopes are the gait's
        meta = {k: v for k, v in meta.items() if k != "compliance"}
    if meta is not None:
        document["meta"] = dict(meta)
    return document


def gait_from_dict(document: Any, source: str = "gait document") -> Gait:
    """Validate a gait-file document and build its gait.

    Args:
      document: parsed JSON (dict).
      source: what to call the document in error messages (usually the file path).

    Returns:
      The gait. Raises GaitFileError with one line naming the problem and ``source``.
    """

    def fail(problem: str) -> GaitFileError:
        return GaitFileError(f"{source}: {problem}")

    if not isinstance(document, dict):
        raise fail(f"expected a JSON object, got {type(document).__name__}")
    problem = _scan(document)
    if problem is not None:
        raise fail(problem)
    missing = [k for k in REQUIRED_KEYS if k not in document]
    if missing:
        raise fail(f"missing key(s) {missing}")
    extra = sorted(k for k in document if k not in REQUIRED_KEYS + OPTIONAL_KEYS)
    if extra:
        raise fail(f"unknown key(s) {extra}")
    if document["format"] != FORMAT:
        raise fail(f"format is {short_repr(document['format'])}, expected {FORMAT!r}")
    version = document["format_version"]
    if type(version) is not int or version != FORMAT_VERSION:
        raise fail(
            f"unsupported format_version {short_repr(version)}; this evogait reads {FORMAT_VERSION}"
        )
    representation = document["representation"]
    if not isinstance(representation, str) or representation not in GAITS:
        raise fail(
            f"unknown representation {short_repr(representation)}; "
            f"expected one of {', '.join(GAITS)}"
        )
    units = document["units"]
    if not isinstance(units, str) or units not in UNITS:
        raise fail(f"unknown units {short_repr(units)}; expected one of {', '.join(UNITS)}")
    period_s = document["period_s"]
    if not _is_number(period_s):
        raise fail(f"period_s must be a number, got {short_repr(period_s)}")
    if not period_s > 0:
        raise fail(f"period_s must be positive, got {period_s}")
    motor_ids = document["motor_ids"]
    if not isinstance(motor_ids, list) or not all(type(i) is int for i in motor_ids):
        raise fail(f"motor_ids must be a list of integers, got {short_repr(motor_ids)}")
    hold = document["hold"]
    if not isinstance(hold, dict):
        raise fail(f"hold must be an object, got {type(hold).__name__}")
    hold_values: dict[int, float] = {}
    for key, value in hold.items():
        if not (key.isascii() and key.isdigit() and len(key) <= 2):
            raise fail(f"hold key {short_repr(key)} is not a servo ID")
        if not _is_number(value):
            raise fail(f"hold[{key}] must be a number, got {type(value).__name__}")
        hold_values[int(key)] = value
    if "name" in document and not isinstance(document["name"], str):
        raise fail(f"name must be a string, got {type(document['name']).__name__}")
    if "meta" in document and not isinstance(document["meta"], dict):
        raise fail(f"meta must be an object, got {type(document['meta']).__name__}")
    robot = document.get("meta", {}).get("robot", DEFAULT_ROBOT)
    if not isinstance(robot, str) or robot not in ROBOTS:
        raise fail(
            f"meta.robot is {short_repr(robot)}, not a known robot; "
            f"expected one of {', '.join(ROBOTS)}"
        )
    compliance = _compliance(document.get("meta", {}).get("compliance"), fail)
    if not isinstance(document["params"], dict):
        raise fail(f"params must be an object, got {type(document['params']).__name__}")
    try:
        gait = GAITS[representation].from_params(
            document["params"], motor_ids, units, period_s, hold_values, robot, compliance
        )
    except (ValueError, TypeError) as error:
        raise fail(str(error).replace("\n", " ")) from None
    problem = servo_range_problem(gait)
    if problem:
        raise fail(problem)
    return gait


def _compliance(value: Any, fail: Any) -> dict[int, int] | None:
    """``meta.compliance`` as {servo ID: slope}; the slopes are checked by Gait."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise fail(f"meta.compliance must be an object, got {type(value).__name__}")
    slopes: dict[int, int] = {}
    for key, slope in value.items():
        if not (key.isascii() and key.isdigit() and len(key) <= 2):
            raise fail(f"meta.compliance key {short_repr(key)} is not a servo ID")
        if type(slope) is not int:
            raise fail(f"meta.compliance[{key}] must be an integer slope, got {short_repr(slope)}")
        if int(key) in slopes:
            raise fail(f"meta.compliance names servo ID {int(key)} twice")
        slopes[int(key)] = slope
    return slopes


def servo_range_problem(gait: Gait, num_phases: int = NUM_CHECK_PHASES) -> str | None:
    """Describe the first target outside the servo range (the robot's tick limits), if any.

    Matrix gaits are checked at every timestamp (linear interpolation cannot leave
    their range); other gaits at phases k / num_phases.

    Args:
      gait: gait to check, values and hold.
      num_phases: phases sampled for non-matrix gaits.

    Returns:
      One-line description naming motor ID and phase/timestamp, or None if all fit.
    """
    units = gait.units
    if gait.hold:
        held = np.asarray(list(gait.hold), dtype=int)
        values = np.asarray(list(gait.hold.values()), dtype=float)
        bad = _outside(values[:, None], held, units, gait.spec)
        if bad is not None:
            row, _, value, lo, hi = bad
            return (
                f"hold value {value:.6g} {units} of motor {held[row]} is outside the "
                f"servo range [{lo:.6g}, {hi:.6g}] {units} ({_ticks_text(gait, held[row])})"
            )
    if isinstance(gait, MatrixGait):
        values = gait.table
        where = "timestamp {j} of {n} (phase {s:.6g})"
    else:
        with np.errstate(all="ignore"):  # overflow is reported below, not warned
            values = gait.values(np.arange(num_phases) / num_phases)
        where = "phase {s:.6g} (sample {j} of {n})"
    n = values.shape[1]
    finite = np.isfinite(values)
    if not finite.all():
        row, col = (int(v) for v in np.argwhere(~finite)[0])
        return (
            f"motor {gait.motor_ids[row]} has no finite target at "
            f"{where.format(j=col, n=n, s=col / n)}: the parameters overflow to "
            f"{values[row, col]}"
        )
    bad = _outside(values, np.asarray(gait.motor_ids), units, gait.spec)
    if bad is None:
        return None
    row, col, value, lo, hi = bad
    return (
        f"motor {gait.motor_ids[row]} leaves the servo range at "
        f"{where.format(j=col, n=n, s=col / n)}: {value:.6g} {units} is outside "
        f"[{lo:.6g}, {hi:.6g}] {units} ({_ticks_text(gait, gait.motor_ids[row])})"
    )


def _ticks_text(gait: Gait, motor_id: int) -> str:
    lo, hi = tick_limits(np.array([motor_id]), robot=gait.spec)
    return f"ticks {lo[0]:.0f}..{hi[0]:.0f}"


def _outside(
    values: np.ndarray, ids: np.ndarray, units: str, spec: RobotSpec | None = None
) -> tuple[int, int, float, float, float] | None:
    """First (row, col, value, lo, hi) of (num_ids, n) values outside the robot's range."""
    lo_rad, hi_rad = servo_range_rad(ids, robot=spec)
    lo, hi = from_rad(lo_rad, units, ids, robot=spec), from_rad(hi_rad, units, ids, robot=spec)
    slack = 1e-9 * (hi - lo)  # absorbs ticks -> rad -> units rounding
    # "not inside" rather than "below or above": NaN compares false both ways.
    inside = (values >= (lo - slack)[:, None]) & (values <= (hi + slack)[:, None])
    if inside.all():
        return None
    row, col = (int(v) for v in np.argwhere(~inside)[0])
    return row, col, float(values[row, col]), float(lo[row]), float(hi[row])


def save_gait(
    gait: Gait,
    path: str | os.PathLike[str],
    name: str | None = None,
    meta: Mapping[str, Any] | None = None,
) -> Path:
    """Validate a gait and write it atomically as a gait file.

    Args:
      gait: gait to save; must pass the same checks as load_gait_file.
      path: destination file; its folder must exist.
      name: optional human-readable name stored in the file.
      meta: optional free-form JSON-serialisable metadata.

    Returns:
      The path written. Raises GaitFileError (old file untouched) if invalid.
    """
    path = Path(path)
    document = gait_to_dict(gait, name=name, meta=meta)
    try:
        text = _dumps(document) + "\n"
    except (TypeError, ValueError) as error:  # NaN or non-JSON object in meta
        raise GaitFileError(f"{path}: cannot encode gait: {error}") from None
    gait_from_dict(json.loads(text), source=str(path))  # what we write must load
    return atomic_write_text(path, text)


def load_gait_file(path: str | os.PathLike[str]) -> Gait:
    """Read and validate a gait file.

    Args:
      path: gait file written by save_gait (or by hand in the same format).

    Returns:
      The gait. Raises GaitFileError naming the file and the problem.
    """
    path = Path(path)
    return gait_from_dict(read_gait_document(path), source=shown(path))


def read_gait_document(path: str | os.PathLike[str]) -> Any:
    """The parsed JSON of a gait file, not yet validated (``gait_from_dict`` does that).

    Read through the one bounded reader of user files (``evogait.userfile``): a regular
    file of at most MAX_FILE_BYTES, nested at most PARSE_DEPTH deep, UTF-8, no NaN or
    infinity, no integer of more than 4300 digits.

    Args:
      path: the gait file.

    Returns:
      The document. Raises GaitFileError (one line naming the file) if unreadable.
    """
    return load_json(
        path,
        "gait file",
        MAX_FILE_BYTES,
        GaitFileError,
        max_depth=PARSE_DEPTH,
        parse_constant=_reject_constant,
        parse_float=_parse_finite_float,
    )


def _reject_constant(token: str) -> float:
    raise ValueError(f"{token} is not allowed in a gait file (values must be finite)")


def _parse_finite_float(token: str) -> float:
    value = float(token)
    if not np.isfinite(value):
        raise ValueError(f"{token} overflows to infinity (values must be finite)")
    return value


def _scan(document: Any) -> str | None:
    """The first problem of a JSON-like tree as a whole, else None.

    Iterative (no recursion limit), and stops after MAX_NODES values, so it costs
    little on any input: nesting deeper than MAX_DEPTH, more than MAX_NODES values,
    and the key path of the first NaN/infinite float.
    """
    stack: list[tuple[Any, str, int]] = [(document, "", 0)]
    num_nodes = 1
    while stack:
        obj, where, depth = stack.pop()
        if isinstance(obj, float) and not np.isfinite(obj):
            return f"{where or 'value'} is NaN or infinite (values must be finite)"
        children: Iterable[tuple[Any, Any]]
        if isinstance(obj, dict):
            children = obj.items()
        elif isinstance(obj, list):
            children = enumerate(obj)
        else:
            continue
        if depth >= MAX_DEPTH:
            where = short_repr(where, 60).strip("'") if where else "document"
            return f"{where} is nested too deeply (at most {MAX_DEPTH} levels)"
        num_nodes += len(obj)
        if num_nodes > MAX_NODES:
            return f"more than {MAX_NODES} values (the biggest gait needs ~{MAX_NODES // 2})"
        # Reversed so that the first offending value in document order is reported.
        for key, value in reversed(list(children)):
            stack.append((value, f"{where}[{key}]" if where else str(key), depth + 1))
    return None


def _is_number(value: Any) -> bool:
    # Any int: one too big for a float is refused by Gait with a clear message.
    return type(value) is int or (type(value) is float and bool(np.isfinite(value)))


def _dumps(obj: Any, indent: str = "") -> str:
    """JSON with one line per key and per row of numbers, NaN rejected."""
    inner = indent + "  "
    if isinstance(obj, dict) and obj:
        items = [f"{inner}{json.dumps(str(k))}: {_dumps(v, inner)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(obj, list) and obj and all(isinstance(v, list) for v in obj):
        rows = [inner + _dumps(v, inner) for v in obj]
        return "[\n" + ",\n".join(rows) + "\n" + indent + "]"
    return json.dumps(obj, allow_nan=False)
