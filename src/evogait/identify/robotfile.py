"""A fit as a robot file (``--robot ROBOT.toml``, ``evogait.robot.file``): the base robot,
the fitted fields as overrides, and how they were fitted (``made_by``)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from evogait.identify.fit import Fit
from evogait.robot.file import RobotFile
from evogait.robot.params import RobotParams, ServoParams

_SERVO_FIELDS = {f.name for f in fields(ServoParams)}
_BODY_FIELDS = {f.name for f in fields(RobotParams)} - {"servo", "name", "disturbance", "mass_kg"}


def robot_file_of(fit: Fit, made_by: dict[str, Any]) -> RobotFile:
    """The robot file of ``fit``: only the fitted fields override the base robot."""
    p = fit.params
    servo, body = {}, {}
    for label in fit.labels:
        if label in _SERVO_FIELDS:
            servo[label] = getattr(p.servo, label)
        elif label.startswith("torso_com_"):
            body["torso_com_offset_m"] = list(p.torso_com_offset_m)
        elif label in _BODY_FIELDS:
            body[label] = getattr(p, label)
    spread = {
        label: [float(lo), float(hi)]
        for label, lo, hi in zip(fit.labels, fit.spread_min, fit.spread_max, strict=True)
    }
    provenance = {
        **made_by,
        "method": fit.method,
        "error_before_ticks": float(fit.error_before),
        "error_after_ticks": float(fit.error_after),
        "spread_over_restarts": spread,
    }
    return RobotFile(robot=p.name, servo=servo, body=body, made_by=provenance)


def per_servo_robot_file(fit, made_by: dict[str, Any]) -> RobotFile:  # noqa: ANN001 -- a PerServoFit
    """The robot file of a per-servo fit: every servo's table entries and the shared
    fields in ``[servo]``, one sd per servo value in ``[uncertainty]``."""
    from evogait.identify.per_servo import PER_SERVO

    sv = fit.params.servo
    servo: dict[str, Any] = {}
    uncertainty: dict[str, Any] = {}
    for coord, (table, _, _) in PER_SERVO.items():
        servo[table] = [[int(i), float(v)] for i, v in getattr(sv, table)]
        uncertainty[table] = [[int(i), float(f.sd[coord])] for i, f in sorted(fit.servos.items())]
    for label in fit.shared_labels:
        servo[label] = float(getattr(sv, label))
    if sv.compliance_slope != ServoParams.compliance_slope:
        servo["compliance_slope"] = int(sv.compliance_slope)
    per = {
        str(i): {
            "error_before_ticks": float(f.error_before),
            "error_after_ticks": float(f.error_after),
            "samples": int(f.samples),
            **({"not_shown": list(f.not_shown)} if f.not_shown else {}),
        }
        for i, f in sorted(fit.servos.items())
    }
    provenance = {
        **made_by,
        "method": "per servo: dead-time grid, CMA-ES, LM; then LM of all with the shared values",
        "error_before_ticks": float(fit.error_before),
        "error_after_ticks": float(fit.error_after),
        "replays": int(fit.evaluations),
        "uncertainty": "one sd: Gauss-Newton of the joint fit, widened for correlated residuals",
        "servos": per,
    }
    return RobotFile(
        robot=fit.params.name,
        servo=servo,
        body={},
        uncertainty=uncertainty,
        made_by=provenance,
    )
