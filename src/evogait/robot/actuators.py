"""The AX-12 compliance controller as MJCF actuators (``ServoParams`` gives the law).

Per servo, with position error e = goal - q, margin d, punch P, stiffness kp and stall
torque S (each servo its own d, P and kp: ``ServoParams``' per-servo tables), the
servo's output is

    tau(e) = 0                                    for |e| <= d
    tau(e) = sign(e) * min(P + kp * (|e| - d), S)  beyond it.

MuJoCo's actuators are affine in (ctrl, q) with a force clamp, and a sum of clamped
affine terms is exactly such a piecewise-linear law. Each servo gets three actuators on
its joint, all driven by the same goal (``ctrl_of``):

    main      clip(kp * e,        +-(S - P + kp * d))
    punch     clip(K * e,         +-(P + K * d))
    dead band -clip((kp + K) * e, +-(kp + K) * d)

Inside the margin the three cancel; beyond it the dead band term is saturated at
-(kp + K) * d, the punch term rises steeply (K = P over a tenth of a tick, finer than
the servo resolves) to P + K * d, and the main term adds kp * e until it saturates:
the sum is sign(e) * min(P + kp * (|e| - d), S) once |e| > d + P / K. The back-EMF is
joint damping (integrated implicitly). Actuator order: all main, all punch, all dead
band, each in the spec's servo order; the main ones carry the joint names.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from evogait import ax12
from evogait.ax12 import RAD_PER_TICK

if TYPE_CHECKING:
    from evogait.robot.params import RobotParams

ACTUATORS_PER_SERVO = 3
"""MJCF actuators per servo: main, punch, dead band."""
PUNCH_RAMP_TICKS = 0.1
"""Width over which the punch step rises (its gain is punch torque / this width)."""


def ctrl_of(goal: np.ndarray) -> np.ndarray:
    """MJCF controls (..., 3 J) of servo goals (..., J) in rad: each goal to its three actuators."""
    goal = np.asarray(goal, dtype=float)
    return np.concatenate([goal] * ACTUATORS_PER_SERVO, axis=-1)


def _general(name: str, joint: str, gain: float, limit: float, lo: float, hi: float) -> str:
    """An actuator clip(gain * (ctrl - q), +-limit) on ``joint``; gain 0: no force at all."""
    if gain == 0.0 or limit <= 0.0:
        gain, clamp = 0.0, ""
    else:
        clamp = f' forcerange="{-limit:.10g} {limit:.10g}"'
    return (
        f'<general name="{name}" joint="{joint}" ctrlrange="{lo:.10g} {hi:.10g}"'
        f' gainprm="{gain:.10g}" biastype="affine" biasprm="0 {-gain:.10g} 0"{clamp}/>'
    )


def create_actuators(p: RobotParams) -> str:
    """The three actuators of every servo of ``p``'s robot (module docstring), each with
    its own stiffness, dead band and punch (``ServoParams.kp_of``, ``margin_rad_of``,
    ``punch_nm_of``; the same for every servo unless the per-servo tables differ)."""
    spec, sv = p.spec, p.servo
    stall = sv.max_torque_nm
    main, steep, dead = [], [], []
    for sid, name in zip(spec.servo_ids, spec.joint_names, strict=True):
        lo, hi = (float(x[0]) for x in ax12.servo_range_rad(np.array([sid]), spec))
        punch, d = sv.punch_nm_of(sid), sv.margin_rad_of(sid)
        k = punch / (PUNCH_RAMP_TICKS * RAD_PER_TICK)
        kp = sv.kp_of(sid)
        main.append(_general(name, name, kp, stall - punch + kp * d, lo, hi))
        steep.append(_general(f"{name}_punch", name, k, punch + k * d, lo, hi))
        # The dead band term's gain is negative: it takes back what the others give.
        dead.append(_general(f"{name}_margin", name, -(kp + k), (kp + k) * d, lo, hi))
    return "\n".join(main + steep + dead)
