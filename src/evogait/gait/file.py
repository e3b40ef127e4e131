"""Gait files: a versioned JSON document per gait, validated on load and on save.

Format (``format_version`` 1)::

    {"format": "evogait-gait", "format_version": 1, "representation": "polynomial",
     "name": "original", "units": "ax12", "period_s": 11.782,
     "motor_ids": [9, ..., 18], "hold": {"1": 333.5, ...},
     "params": {...representation-specific, see Gait.to_params...},
     "meta": {...free-form...}}

``name`` and ``meta`` are optional; every other key is required and no others are
allowed. NaN and Infinity are rejected anywhere, and every target must lie within the
servo range (ticks 0..1023), checked on ``num_phases`` phases for function gaits and on
every timestamp for matrix gaits. Saving writes a temporary file in the target folder
and renames it over the target (``os.replace``), so a failed save never leaves a
partial file or clobbers the old one.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from evogait.atomic import atomic_write_text
from evogait.gait.base import Gait
from evogait.gait.matrix import MatrixGait
from evogait.units import UNITS, from_rad, servo_range_rad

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


class GaitFileError(ValueError):
    """A gait file (or a gait about to be saved) is missing, malformed or invalid."""


def gait_to_dict(
    gait: Gait, name: str | None = None, meta: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The JSON document of a gait.

    Args:
      gait: any registered gait.
      name: optional human-readable name.
      meta: optional free-form JSON-serialisable metadata.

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
    from evogait.gait import GAITS  # the registry imports this module

    def fail(problem: str) -> GaitFileError:
        return GaitFileError(f"{source}: {problem}")

    if not isinstance(document, dict):
        raise fail(f"expected a JSON object, got {type(document).__name__}")
    where = _nonfinite_path(document, "")
    if where is not None:
        raise fail(f"{where} is NaN or infinite (values must be finite)")
    missing = [k for k in REQUIRED_KEYS if k not in document]
    if missing:
        raise fail(f"missing key(s) {missing}")
    extra = sorted(k for k in document if k not in REQUIRED_KEYS + OPTIONAL_KEYS)
    if extra:
        raise fail(f"unknown key(s) {extra}")
    if document["format"] != FORMAT:
        raise fail(f"format is {document['format']!r}, expected {FORMAT!r}")
    version = document["format_version"]
    if type(version) is not int or version != FORMAT_VERSION:
        raise fail(f"unsupported format_version {version!r}; this evogait reads {FORMAT_VERSION}")
    representation = document["representation"]
    if not isinstance(representation, str) or representation not in GAITS:
        raise fail(f"unknown representation {representation!r}; expected one of {', '.join(GAITS)}")
    units = document["units"]
    if not isinstance(units, str) or units not in UNITS:
        raise fail(f"unknown units {units!r}; expected one of {', '.join(UNITS)}")
    period_s = document["period_s"]
    if not _is_number(period_s):
        raise fail(f"period_s must be a number, got {type(period_s).__name__}")
    if not period_s > 0:
        raise fail(f"period_s must be positive, got {period_s}")
    motor_ids = document["motor_ids"]
    if not isinstance(motor_ids, list) or not all(type(i) is int for i in motor_ids):
        raise fail(f"motor_ids must be a list of integers, got {motor_ids!r}")
    hold = document["hold"]
    if not isinstance(hold, dict):
        raise fail(f"hold must be an object, got {type(hold).__name__}")
    hold_values: dict[int, float] = {}
    for key, value in hold.items():
        if not (key.isascii() and key.isdigit()):
            raise fail(f"hold key {key!r} is not a servo ID")
        if not _is_number(value):
            raise fail(f"hold[{key}] must be a number, got {type(value).__name__}")
        hold_values[int(key)] = value
    if "name" in document and not isinstance(document["name"], str):
        raise fail(f"name must be a string, got {type(document['name']).__name__}")
    if "meta" in document and not isinstance(document["meta"], dict):
        raise fail(f"meta must be an object, got {type(document['meta']).__name__}")
    if not isinstance(document["params"], dict):
        raise fail(f"params must be an object, got {type(document['params']).__name__}")
    try:
        gait = GAITS[representation].from_params(
            document["params"], motor_ids, units, period_s, hold_values
        )
    except (ValueError, TypeError) as error:
        raise fail(str(error).replace("\n", " ")) from None
    problem = servo_range_problem(gait)
    if problem:
        raise fail(problem)
    return gait


def servo_range_problem(gait: Gait, num_phases: int = NUM_CHECK_PHASES) -> str | None:
    """Describe the first target outside the servo range (ticks 0..1023), if any.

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
        bad = _outside(values[:, None], held, units)
        if bad is not None:
            row, _, value, lo, hi = bad
            return (
                f"hold value {value:.6g} {units} of motor {held[row]} is outside the "
                f"servo range [{lo:.6g}, {hi:.6g}] {units} (ticks 0..1023)"
            )
    if isinstance(gait, MatrixGait):
        values = gait.table
        where = "timestamp {j} of {n} (phase {s:.6g})"
    else:
        values = gait.values(np.arange(num_phases) / num_phases)
        where = "phase {s:.6g} (sample {j} of {n})"
    bad = _outside(values, np.asarray(gait.motor_ids), units)
    if bad is None:
        return None
    row, col, value, lo, hi = bad
    n = values.shape[1]
    return (
        f"motor {gait.motor_ids[row]} leaves the servo range at "
        f"{where.format(j=col, n=n, s=col / n)}: {value:.6g} {units} is outside "
        f"[{lo:.6g}, {hi:.6g}] {units} (ticks 0..1023)"
    )


def _outside(
    values: np.ndarray, ids: np.ndarray, units: str
) -> tuple[int, int, float, float, float] | None:
    """First (row, col, value, lo, hi) of (num_ids, n) values outside the range."""
    lo_rad, hi_rad = servo_range_rad(ids)
    lo, hi = from_rad(lo_rad, units, ids), from_rad(hi_rad, units, ids)
    slack = 1e-9 * (hi - lo)  # absorbs ticks -> rad -> units rounding
    bad = (values < (lo - slack)[:, None]) | (values > (hi + slack)[:, None])
    if not bad.any():
        return None
    row, col = (int(v) for v in np.argwhere(bad)[0])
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
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        raise GaitFileError(f"{path}: cannot read gait file: {reason}") from None
    try:
        document = json.loads(
            text, parse_constant=_reject_constant, parse_float=_parse_finite_float
        )
    except json.JSONDecodeError as error:
        raise GaitFileError(f"{path}: not valid JSON: {error}") from None
    except ValueError as error:  # from the two parse hooks
        raise GaitFileError(f"{path}: {error}") from None
    return gait_from_dict(document, source=str(path))


def _reject_constant(token: str) -> float:
    raise ValueError(f"{token} is not allowed in a gait file (values must be finite)")


def _parse_finite_float(token: str) -> float:
    value = float(token)
    if not np.isfinite(value):
        raise ValueError(f"{token} overflows to infinity (values must be finite)")
    return value


def _nonfinite_path(obj: Any, where: str) -> str | None:
    """Key path of the first NaN/infinite float in a JSON-like tree, else None."""
    if isinstance(obj, float) and not np.isfinite(obj):
        return where or "value"
    children: Iterable[tuple[Any, Any]]
    if isinstance(obj, dict):
        children = obj.items()
    elif isinstance(obj, list):
        children = enumerate(obj)
    else:
        return None
    for key, value in children:
        found = _nonfinite_path(value, f"{where}[{key}]" if where else str(key))
        if found is not None:
            return found
    return None


def _is_number(value: Any) -> bool:
    return type(value) in (int, float) and bool(np.isfinite(value))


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
