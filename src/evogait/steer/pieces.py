"""A steering gait cut into the pieces a motion file or a robot program plays.

Every gait of a set is played as ``entry`` (a ramp from the ready pose to its mean pose),
``fade_in`` (its first cycle, motion faded in), ``loop`` (one plain cycle, repeated),
``fade_out`` (a last cycle, faded out to the mean pose) and ``exit`` (a ramp back to
the ready pose): exactly what ``Timeline.play`` plays for the same gait (a faded loop of
N cycles is fade_in + (N - 2) x loop + fade_out, ``FADE_CYCLES`` = 1), so a switch on
the robot or in a motion file is the switch the simulator checked.

``sample`` gives a piece's targets on a time grid, in rad; ``to_ticks`` rounds them to
robot ticks through a calibration and passes them through the safety gate
(``transfer.playback.check_commands``: finite, whole, within the limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evogait.gait.base import Gait
from evogait.steer.gaitset import ROLES, GaitSet
from evogait.steer.timeline import Loop, Ramp, mean_pose, ramp_duration, ready_pose

PIECES = ("entry", "fade_in", "loop", "fade_out", "exit")
"""The pieces of a gait in playing order (loop repeats)."""


@dataclass(frozen=True, eq=False)
class GaitPieces:
    """One role's gait in pieces; each piece has ``duration_s`` and ``targets(tau)``."""

    role: str
    gait: Gait
    entry: Ramp
    fade_in: Loop
    loop: Loop
    fade_out: Loop
    exit: Ramp

    def piece(self, name: str) -> Ramp | Loop:
        if name not in PIECES:
            raise ValueError(f"no piece {name!r}; pieces: {', '.join(PIECES)}")
        return getattr(self, name)


def gait_pieces(role: str, gait: Gait, speed_rad_s: float) -> GaitPieces:
    """Cut ``gait`` into its pieces; the ramps plan for ``speed_rad_s`` (the speed cap)."""
    spec = gait.spec
    ready, mean = ready_pose(spec), mean_pose(gait)
    period = float(gait.period_s)
    return GaitPieces(
        role=role,
        gait=gait,
        entry=Ramp(ready, mean, ramp_duration(ready, mean, speed_rad_s), f"{role} entry"),
        fade_in=Loop(gait, 1, period, 0.0, mean, f"{role} fade in"),
        loop=Loop(gait, 1, 0.0, 0.0, mean, f"{role} loop"),
        fade_out=Loop(gait, 1, 0.0, period, mean, f"{role} fade out"),
        exit=Ramp(mean, ready, ramp_duration(mean, ready, speed_rad_s), f"{role} exit"),
    )


def set_pieces(gaits: GaitSet, speed_rad_s: float) -> dict[str, GaitPieces]:
    """Every role of a set in pieces, in ``ROLES`` order."""
    return {role: gait_pieces(role, gaits[role], speed_rad_s) for role in ROLES}


def sample(piece: Ramp | Loop, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(times_s (n,), targets (n, num_servos) rad) of a piece on a grid of about
    ``step_s``: n whole steps that divide its duration, from 0 up to (not including) its
    end; the next piece's first row is this one's end (pieces join without a gap)."""
    if not step_s > 0:
        raise ValueError(f"step_s must be positive, got {step_s}")
    n = max(1, int(math.floor(piece.duration_s / step_s + 0.5)))
    times = np.arange(n) * (piece.duration_s / n)
    return times, piece.targets(times)


def to_ticks(targets_rad: np.ndarray, calibration, times_s: np.ndarray | None = None) -> np.ndarray:
    """(n, num_servos) int robot ticks of the targets, through the calibration and the
    safety gate (LimitError naming servo and time when a target is not sendable)."""
    from evogait.transfer.playback import check_commands

    with np.errstate(all="ignore"):
        raw = np.floor(calibration.to_ticks(np.asarray(targets_rad, float)) + 0.5)
    ticks, _ = check_commands(raw, None, calibration, times_s)
    return ticks
