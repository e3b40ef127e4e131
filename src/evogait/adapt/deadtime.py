"""Dead-time compensation: each servo's trajectory sent earlier by its own extra delay.

A servo acts on a goal its latency after it was sent (``ServoParams.latency_of``). When
the servos of one robot have different latencies, a gait's joints move out of step with
one another on that robot. Compensation shifts each driven servo's column of the gait's
table earlier by ``latency_j - min_k latency_k``: the servo then acts at gait time t on
the goal of t - min latency, as every servo of a robot with one common latency does. A
common shift changes nothing for a periodic gait (it is a shift of the start), so only
the differences are sent.

The result is a ``MatrixGait`` (a table, which ``play``, the CM-530 program and the
``.mtn`` export all carry): the source gait sampled at phase s + shift_j / period for
column j, at RESAMPLE times the source's own columns (at least MIN_TIMESTAMPS), so the
shifted samples are the source gait's own values, not an interpolation of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from evogait.gait.base import MAX_TIMESTAMPS, Gait
from evogait.gait.matrix import MatrixGait
from evogait.robot.params import RobotParams

RESAMPLE = 4
"""Columns of the compensated table per column of a source table."""
MIN_TIMESTAMPS = 128
"""Fewest columns of a compensated table (a function gait has none of its own)."""


def shifts_s(gait: Gait, robot: RobotParams) -> dict[int, float]:
    """Per driven servo ID, how much earlier it is sent: its latency beyond the smallest
    latency of the robot's servos (s, >= 0)."""
    ids = robot.spec.servo_ids
    latency = {sid: robot.servo.latency_of(sid) for sid in ids}
    common = min(latency.values())
    return {int(sid): float(latency[sid] - common) for sid in gait.motor_ids}


def timestamps_for(gait: Gait) -> int:
    """Columns of the compensated table of ``gait`` (module docstring)."""
    own = gait.num_timestamps if isinstance(gait, MatrixGait) else 0
    return int(min(MAX_TIMESTAMPS, max(MIN_TIMESTAMPS, RESAMPLE * own)))


def shift_columns(gait: Gait, shifts: Mapping[int, float]) -> MatrixGait:
    """``gait`` as a table whose servo ``i`` is ``shifts[i]`` seconds earlier (missing
    IDs: 0; a negative shift sends it later)."""
    t = timestamps_for(gait)
    phase = np.arange(t) / t
    rows = []
    for row, sid in enumerate(gait.motor_ids):
        s = (phase + float(shifts.get(int(sid), 0.0)) / float(gait.period_s)) % 1.0
        rows.append(gait.values(s)[row])
    return replace(gait.to_matrix(t), table=np.asarray(rows))


def compensate(gait: Gait, robot: RobotParams) -> tuple[MatrixGait, dict[int, float]]:
    """``gait`` compensated for ``robot``'s dead times, and the shift of each servo (s).

    A robot whose servos share one latency gets the gait back as a table, unshifted.
    """
    shifts = shifts_s(gait, robot)
    return shift_columns(gait, shifts), shifts


def equalised(robot: RobotParams) -> RobotParams:
    """``robot`` as a compensated gait meets it: every servo at the smallest latency (the
    model an adaptation searches on when its result is compensated afterwards)."""
    common = min(robot.servo.latency_of(i) for i in robot.spec.servo_ids)
    return replace(robot, servo=replace(robot.servo, latency_s=common, joint_latencies_s=()))
