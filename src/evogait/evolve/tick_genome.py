"""Gaits in AX-12 ticks as the genomes build them: genome <-> matrix gait, hold, more servos.

Every genome's genes are servo ticks in [TICK_LO, TICK_HI]. ``genome_of`` samples a gait
to a (motors x timestamps) tick genome and ``gait_of`` makes the matrix gait of one,
with its template's robot, motors, hold (``hold_in_ticks``), period and compliance;
``with_driven`` has a gait drive more servos, standing still where it held them. The
tick matrix (``problem.TickMatrix``) and the oscillator genome (``oscillator``) both
decode through here.
"""

from __future__ import annotations

import numpy as np

from evogait import units
from evogait.gait import Gait, MatrixGait

TICK_LO, TICK_HI = 0.0, float(units.TICKS_MAX)
"""Gene bounds of the tick matrix: the AX-12's whole range."""


def genome_of(gait: Gait, num_timestamps: int) -> np.ndarray:
    """(M, T) genome in ticks: the gait sampled at T timestamps."""
    table = gait.to_matrix(num_timestamps).table
    ids, robot = np.array(gait.motor_ids), gait.spec
    rad = units.to_rad(table.T, gait.units, ids, robot=robot)
    return units.rad_to_ticks(rad, ids, robot=robot).T.copy()


def hold_in_ticks(template: Gait) -> dict[int, float]:
    """The template's held servos and values, in ticks."""
    ids, robot = np.array(sorted(template.hold)), template.spec
    if not ids.size:
        return {}
    vals = np.array([template.hold[i] for i in ids])
    rad = units.to_rad(vals, template.units, ids, robot=robot)
    ticks = units.from_rad(rad, "ax12", ids, robot=robot)
    return dict(zip(ids.tolist(), ticks.tolist(), strict=True))


def gait_of(genome: np.ndarray, template: Gait) -> MatrixGait:
    """Matrix gait in ticks with the template's robot, motors, hold pose (in ticks),
    period and compliance slopes."""
    return MatrixGait(
        table=np.clip(genome, TICK_LO, TICK_HI),
        motor_ids=template.motor_ids,
        units="ax12",
        period_s=template.period_s,
        hold=hold_in_ticks(template),
        robot=template.robot,
        compliance=template.compliance,
    )


SAMPLES = 64
"""Columns of the matrix gaits ``with_driven`` makes and the oscillator decodes to: a
2-harmonic joint curve to within 0.2 % of its amplitude under linear interpolation."""


def with_driven(gait: Gait, motor_ids: tuple[int, ...]) -> Gait:
    """``gait`` driving ``motor_ids`` (a superset of its own, in that order): a matrix gait
    in ticks whose new rows stand still where ``gait`` holds them (its ``hold``, else the
    ready pose), so it plays exactly as before. ``gait`` itself when nothing is added.

    Raises ValueError if ``gait`` drives a servo ``motor_ids`` lacks.
    """
    own = tuple(gait.motor_ids)
    if own == tuple(motor_ids):
        return gait
    missing = [i for i in own if i not in motor_ids]
    if missing:
        raise ValueError(f"the gait drives servo(s) {missing} that the genome does not")
    spec, ids = gait.spec, np.array(own)
    table = gait.to_matrix(SAMPLES).table
    rad = units.to_rad(table.T, gait.units, ids, robot=spec)
    ticks = units.rad_to_ticks(rad, ids, robot=spec).T  # (M, S)
    held = hold_in_ticks(gait)
    rows = []
    for i in motor_ids:
        if i in own:
            rows.append(ticks[own.index(i)])
        else:
            still = held.get(i, float(spec.ready_pose_ticks[spec.servo_ids.index(i)]))
            rows.append(np.full(SAMPLES, still))
    return MatrixGait(
        table=np.array(rows),
        motor_ids=tuple(motor_ids),
        units="ax12",
        period_s=gait.period_s,
        hold={i: v for i, v in held.items() if i not in motor_ids},
        robot=gait.robot,
        compliance=gait.compliance,
    )


__all__ = [
    "SAMPLES",
    "TICK_HI",
    "TICK_LO",
    "gait_of",
    "genome_of",
    "hold_in_ticks",
    "with_driven",
]
