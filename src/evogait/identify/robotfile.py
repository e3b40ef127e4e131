"""Write a fit as a robot file (``--robot ROBOT.toml``): the base robot plus overrides.

Layout (the robot file's): a top-level ``robot = "<name>"``, a ``[servo]`` table of
``ServoParams`` fields and a ``[body]`` table of ``RobotParams`` fields, each holding
only what differs from the base robot's defaults by choice: here the fitted fields,
and the mass the recordings were made at. Written by a small TOML writer (strings,
booleans, numbers and arrays of numbers are all it needs); ``tomllib`` reads it back.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from pathlib import Path

from evogait.atomic import atomic_write_text
from evogait.identify.fit import Fit
from evogait.robot.params import RobotParams, ServoParams

_SERVO_FIELDS = {f.name for f in fields(ServoParams)}
_BODY_FIELDS = {f.name for f in fields(RobotParams)} - {"servo", "name", "disturbance"}


def _value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"robot file: {v} cannot be written")
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"robot file: cannot write {type(v).__name__}")


def robot_file_text(fit: Fit, fitted_fields: dict[str, set[str]], comments: list[str]) -> str:
    """TOML text of ``fit.params`` restricted to ``fitted_fields`` ({"servo": ..., "body": ...})."""
    p = fit.params
    lines = [f"# {c}" for c in comments] + [f"robot = {_value(p.name)}", ""]
    for table, obj, allowed in (("servo", p.servo, _SERVO_FIELDS), ("body", p, _BODY_FIELDS)):
        names = sorted(fitted_fields.get(table, set()) & allowed)
        if names:
            lines.append(f"[{table}]")
            lines += [f"{n} = {_value(getattr(obj, n))}" for n in names]
            lines.append("")
    text = "\n".join(lines)
    tomllib.loads(text)  # the writer's own check: what it wrote parses
    return text


def fitted_fields(fit: Fit, mass_recorded: bool) -> dict[str, set[str]]:
    """The robot file's tables and fields of a fit (its labels name them)."""
    servo, body = set(), set()
    for label in fit.labels:
        if label in _SERVO_FIELDS:
            servo.add(label)
        elif label.startswith("torso_com_"):
            body.add("torso_com_offset_m")
        elif label in _BODY_FIELDS:
            body.add(label)
    if mass_recorded:
        body.add("mass_kg")
    return {"servo": servo, "body": body}


def write_robot_file(path: str | Path, text: str) -> Path:
    """Write the robot file atomically."""
    return atomic_write_text(Path(path), text)
