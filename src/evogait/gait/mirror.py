"""A gait's mirror image: the left and right servos swap, each angle reflected in the
robot's sagittal plane, so a sidestep right becomes a sidestep left and a turn right a
turn left.

Joint angles are reflected in radians (zero at each joint's kinematic zero): a right
joint's angle q becomes its left twin's m * q, with m = +-1 from the joint axes (the axis
of the right joint reflected in the x-z plane, dotted with the left one's; the same sign
the oscillator genome's symmetric mode uses). Servos without a twin (none on the Type A)
keep their own angles. The held pose and the compliance slopes swap with their servos.

Example:
  >>> from evogait.gait import original_gait
  >>> g = original_gait()
  >>> twice = mirrored(mirrored(g))
  >>> bool(abs(twice.to_matrix(8).table - g.to_matrix(8).table).max() < 1e-9)
  True
"""

from __future__ import annotations

import numpy as np

from evogait import units
from evogait.gait.base import Gait
from evogait.gait.matrix import MatrixGait


def twin_of(spec, servo_id: int) -> int | None:
    """The servo mirroring ``servo_id`` ('r_x' <-> 'l_x'), or None."""
    name = spec.joint_names[spec.servo_ids.index(servo_id)]
    side = {"r_": "l_", "l_": "r_"}.get(name[:2])
    if side is None:
        return None
    other = side + name[2:]
    return spec.servo_ids[spec.joint_names.index(other)] if other in spec.joint_names else None


def mirror_sign(spec, a: int, b: int) -> float:
    """+1 or -1: the angle of ``b`` that mirrors a rise of ``a`` (from the joint axes).

    Raises ValueError when the two do not turn about mirrored axes.
    """
    axis_a = np.array(spec.joint_axes[spec.servo_ids.index(a)], dtype=float)
    axis_b = np.array(spec.joint_axes[spec.servo_ids.index(b)], dtype=float)
    dot = float(np.dot(axis_a * np.array([-1.0, 1.0, -1.0]), axis_b))
    if abs(abs(dot) - 1.0) > 1e-9:
        raise ValueError(f"servos {a} and {b} do not turn about mirrored axes")
    return float(np.sign(dot))


def mirrored(gait: Gait, samples: int = 64) -> MatrixGait:
    """``gait``'s mirror image as a matrix gait of ``samples`` columns (in the gait's
    units; a matrix gait keeps its own columns).

    Raises ValueError if a driven servo's twin is held rather than driven (the mirror
    would have to drive a held servo).
    """
    spec = gait.spec
    matrix = gait if isinstance(gait, MatrixGait) else gait.to_matrix(samples)
    ids = list(matrix.motor_ids)
    rad = units.to_rad(matrix.table.T, matrix.units, np.array(ids), robot=spec).T  # (M, S)
    out = np.empty_like(rad)
    for k, servo_id in enumerate(ids):
        twin = twin_of(spec, servo_id)
        if twin is None:
            out[k] = rad[k]
            continue
        if twin not in ids:
            raise ValueError(f"servo {servo_id} is driven but its twin {twin} is not")
        out[k] = mirror_sign(spec, twin, servo_id) * rad[ids.index(twin)]
    table = units.from_rad(out.T, matrix.units, np.array(ids), robot=spec).T
    hold = {}
    for servo_id in matrix.hold:
        twin = twin_of(spec, servo_id)
        source = servo_id if twin is None or twin not in matrix.hold else twin
        q = units.to_rad(np.array([matrix.hold[source]]), matrix.units, np.array([source]),
                         robot=spec)  # fmt: skip
        if source != servo_id:
            q = mirror_sign(spec, source, servo_id) * q
        hold[servo_id] = float(units.from_rad(q, matrix.units, np.array([servo_id]), robot=spec)[0])
    compliance = None
    if matrix.compliance:
        compliance = {}
        for servo_id in matrix.compliance:
            twin = twin_of(spec, servo_id)
            source = twin if twin is not None and twin in matrix.compliance else servo_id
            compliance[servo_id] = matrix.compliance[source]
    return MatrixGait(
        table=table,
        motor_ids=tuple(ids),
        units=matrix.units,
        period_s=matrix.period_s,
        hold=hold,
        robot=matrix.robot,
        compliance=compliance,
    )


__all__ = ["mirror_sign", "mirrored", "twin_of"]
