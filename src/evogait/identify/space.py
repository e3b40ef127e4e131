"""The parameters ``evogait identify`` can fit, each in a documented box.

CMA-ES searches the unit cube; each parameter maps its coordinates linearly onto its
box. A box bounds what a real AX-12 robot plausibly has (fact sheet section 5):

    kp            servo.stiffness_scale     0.3 .. 2     (whole-robot fit: 0.75-1.08)
    damping       servo.damping_scale       0.3 .. 3     (back-EMF damping factor)
    latency       servo.latency_s           0 .. 0.1 s   (measured 17.4-50.2 ms)
    armature      servo.armature_kgm2       0.2 .. 5 x nominal (0.001-0.025 kg m^2)
    friction      servo.frictionloss_nm     0 .. 5 x nominal (0-0.1 N m)
    backlash      servo.backlash_rad        0 .. 0.02 rad
    torso_com     body.torso_com_offset_m   x, y in -0.02 .. 0.02 m (z kept)
    floor_friction body.floor_friction      0.3 .. 1.5
    strength      servo.stall_torque_nm     0.5 .. 1.5 x nominal (a unit's own strength;
                                            it scales kp, damping, punch and the stall)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from evogait.errors import InputError
from evogait.robot.params import RobotParams


@dataclass(frozen=True)
class Parameter:
    """One fitted quantity: its RobotParams field(s), box, and how to read and set it."""

    name: str
    labels: tuple[str, ...]
    """One label per coordinate (the table's rows)."""
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    get_fn: Callable[[RobotParams], tuple[float, ...]]
    set_fn: Callable[[RobotParams, np.ndarray], RobotParams]
    relative: bool = False
    """The box is in multiples of the nominal value (armature, friction)."""

    def box(self, nominal: RobotParams) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.array(self.lo), np.array(self.hi)
        if self.relative:
            base = np.array(self.get_fn(nominal))
            return lo * base, hi * base
        return lo, hi


def _servo(field: str) -> tuple[Callable, Callable]:
    def get(p: RobotParams) -> tuple[float, ...]:
        return (float(getattr(p.servo, field)),)

    def put(p: RobotParams, v: np.ndarray) -> RobotParams:
        return replace(p, servo=replace(p.servo, **{field: float(v[0])}))

    return get, put


def _com_get(p: RobotParams) -> tuple[float, ...]:
    return tuple(float(x) for x in p.torso_com_offset_m[:2])


def _com_set(p: RobotParams, v: np.ndarray) -> RobotParams:
    z = p.torso_com_offset_m[2]
    return replace(p, torso_com_offset_m=(float(v[0]), float(v[1]), float(z)))


def _friction_set(p: RobotParams, v: np.ndarray) -> RobotParams:
    return replace(p, floor_friction=float(v[0]))


PARAMETERS: dict[str, Parameter] = {
    "kp": Parameter("kp", ("stiffness_scale",), (0.3,), (2.0,), *_servo("stiffness_scale")),
    "damping": Parameter("damping", ("damping_scale",), (0.3,), (3.0,), *_servo("damping_scale")),
    "latency": Parameter("latency", ("latency_s",), (0.0,), (0.1,), *_servo("latency_s")),
    "armature": Parameter(
        "armature", ("armature_kgm2",), (0.2,), (5.0,), *_servo("armature_kgm2"), relative=True
    ),
    "friction": Parameter(
        "friction", ("frictionloss_nm",), (0.0,), (5.0,), *_servo("frictionloss_nm"), relative=True
    ),
    "strength": Parameter(
        "strength", ("stall_torque_nm",), (0.5,), (1.5,), *_servo("stall_torque_nm"), relative=True
    ),
    "backlash": Parameter("backlash", ("backlash_rad",), (0.0,), (0.02,), *_servo("backlash_rad")),
    "torso_com": Parameter(
        "torso_com",
        ("torso_com_x_m", "torso_com_y_m"),
        (-0.02, -0.02),
        (0.02, 0.02),
        _com_get,
        _com_set,
    ),
    "floor_friction": Parameter(
        "floor_friction",
        ("floor_friction",),
        (0.3,),
        (1.5,),
        lambda p: (float(p.floor_friction),),
        _friction_set,
    ),
}
"""Fittable parameters by ``--params`` name (module docstring)."""


def parse_params(names: str | Sequence[str]) -> tuple[str, ...]:
    """Parameter names from "kp,damping" or a sequence; InputError (one line) if unknown."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    out = tuple(names)
    if not out:
        raise InputError("`params`: name at least one parameter")
    for name in out:
        if name not in PARAMETERS:
            raise InputError(
                f"`params`: unknown parameter {name!r}; choose from {', '.join(PARAMETERS)}"
            )
    if len(set(out)) != len(out):
        raise InputError("`params`: a parameter is named twice")
    return out


class Space:
    """The unit cube of CMA-ES <-> RobotParams, for the named parameters around ``nominal``."""

    def __init__(self, names: Sequence[str], nominal: RobotParams):
        self.params = [PARAMETERS[n] for n in parse_params(list(names))]
        self.nominal = nominal
        boxes = [p.box(nominal) for p in self.params]
        self.lo = np.concatenate([b[0] for b in boxes])
        self.hi = np.concatenate([b[1] for b in boxes])
        self.labels = [lab for p in self.params for lab in p.labels]

    @property
    def dim(self) -> int:
        return len(self.lo)

    def values(self, params: RobotParams) -> np.ndarray:
        """The physical values of the named parameters of ``params``."""
        return np.concatenate([np.array(p.get_fn(params), dtype=float) for p in self.params])

    def to_unit(self, values: np.ndarray) -> np.ndarray:
        span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        return np.clip((np.asarray(values) - self.lo) / span, 0.0, 1.0)

    def from_unit(self, x: np.ndarray) -> np.ndarray:
        return self.lo + np.clip(np.asarray(x, dtype=float), 0.0, 1.0) * (self.hi - self.lo)

    def apply(self, values: np.ndarray) -> RobotParams:
        """``nominal`` with the named parameters set to ``values`` (physical units)."""
        out, i = self.nominal, 0
        for p in self.params:
            n = len(p.labels)
            out = p.set_fn(out, np.asarray(values[i : i + n]))
            i += n
        return out
