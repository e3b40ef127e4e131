"""The calibration test of one servo: the goal rows ``evogait calibrate`` sends.

One protocol, used both where it is played (``live.calibrate``, on the robot hung on a
stand) and where it is synthesised (``identify.synthetic.servo_test_recording``, the
ground truth of the per-servo identification), so the two can never drift apart.

For the tested joint, every other servo holding the ready pose, and for each compliance
slope in turn (the gaits' own, 32, by default):

    hold       0.30 s at the ready pose
    big steps  +A, 0, -A, 0             each held 0.35 s   (A = 20 ticks)
    small      +a, 0, -a, 0             each held 0.30 s   (a = 4 ticks: dead band, punch)
    chirp      C sin(2 pi f(t) t)       2.5 s, f from 0.5 to 3 Hz, one row per 24 ms
    hold       0.30 s at the ready pose

About 5.7 s per slope. The chirp's fastest row-to-row change (3 Hz x 15 ticks, about
280 ticks/s) is a third of the default speed cap (400 units, about 900 ticks/s), and
every row stays within A of the ready pose, so the test meets the same gate as any gait
(``transfer.playback.check_plan``). The rows are whole ticks, as the bus sends them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

CONTROL_STEP_S = 0.024
"""Row spacing of the chirp: the live player's and the CM-530's 24 ms rows."""
DEFAULT_SLOPES: tuple[int, ...] = (32,)
"""The compliance slopes tested: the one the built-in and stock gaits play at."""
BIG_TICKS = 20
SMALL_TICKS = 4
CHIRP_TICKS = 15
CHIRP_S = 2.5
CHIRP_HZ = (0.5, 3.0)
HOLD_S = 0.30
BIG_HOLD_S = 0.35
SMALL_HOLD_S = 0.30


@dataclass(frozen=True)
class ServoTest:
    """The rows of one servo's test, relative to the ready pose."""

    offsets: np.ndarray
    """(R,) whole-tick offsets of the tested servo from its ready-pose tick, per row."""
    times_s: np.ndarray
    """(R,) when each row is sent, s from the first."""
    slopes: np.ndarray
    """(R,) compliance slope of each row."""
    duration_s: float
    """From the first row to the end of the last row's hold."""

    @property
    def reach_ticks(self) -> int:
        """The furthest any row goes from the ready pose."""
        return int(np.abs(self.offsets).max())


def _one_slope() -> tuple[list[int], list[float]]:
    """(offsets, hold of each row) of one slope's block."""
    offsets, holds = [0], [HOLD_S]
    for a, hold in ((BIG_TICKS, BIG_HOLD_S), (SMALL_TICKS, SMALL_HOLD_S)):
        offsets += [a, 0, -a, 0]
        holds += [hold] * 4
    n = int(round(CHIRP_S / CONTROL_STEP_S))
    t = np.arange(n) * CONTROL_STEP_S
    f0, f1 = CHIRP_HZ
    phase = 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / CHIRP_S * t**2)
    offsets += np.round(CHIRP_TICKS * np.sin(phase)).astype(int).tolist()
    holds += [CONTROL_STEP_S] * n
    offsets.append(0)
    holds.append(HOLD_S)
    return offsets, holds


def servo_test(slopes: Sequence[int] = DEFAULT_SLOPES) -> ServoTest:
    """The test's rows at each of ``slopes`` in turn (module docstring)."""
    if not slopes:
        raise ValueError("servo_test: name at least one compliance slope")
    offsets, holds, slope_rows = [], [], []
    for slope in slopes:
        o, h = _one_slope()
        offsets += o
        holds += h
        slope_rows += [int(slope)] * len(o)
    holds_arr = np.asarray(holds, dtype=float)
    times = np.concatenate([[0.0], np.cumsum(holds_arr)[:-1]])
    return ServoTest(
        offsets=np.asarray(offsets, dtype=int),
        times_s=times,
        slopes=np.asarray(slope_rows, dtype=int),
        duration_s=float(holds_arr.sum()),
    )
