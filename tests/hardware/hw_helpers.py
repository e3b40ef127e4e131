"""Shared helpers of the hardware tests (an importable module; fixtures live in conftest.py).

Test modules import these by this unique name: ``from conftest import`` would resolve to
whichever conftest.py pytest loaded last (tests/viz/conftest.py, say).
"""

from __future__ import annotations

import numpy as np

from evogait.gait import MatrixGait
from evogait.robot.bioloid_a.constants import GAIT_IDS, READY_POSE_TICKS
from evogait.transfer.calibration import DEFAULT_SPEED_CAP, Calibration

PRESENT = {i: 512 + (i % 5) * 20 - 40 for i in range(1, 19)}
"""A limp robot's pose: the emulated servos' present positions."""
CAP = DEFAULT_SPEED_CAP
"""The default calibration's speed cap."""
LATENCY = ("--latency-ms", "100")
"""Give a busy CI machine 202 ms instead of 34 ms to answer a status packet."""


def small_gait(
    period_s: float = 0.25, num_timestamps: int = 10, amplitude: float = 12.0
) -> MatrixGait:
    """Legs swing +-amplitude ticks around the Robotis ready pose (IDs 9..18)."""
    base = np.asarray(READY_POSE_TICKS, dtype=float)[np.asarray(GAIT_IDS) - 1]
    phase = np.arange(num_timestamps) / num_timestamps
    rows = [
        base[i] + amplitude * np.sin(2 * np.pi * (phase + 0.1 * i)) for i in range(len(GAIT_IDS))
    ]
    return MatrixGait(table=np.asarray(rows), motor_ids=GAIT_IDS, units="ax12", period_s=period_s)


def check_every_command_was_safe(emu, cal: Calibration | None = None) -> None:  # noqa: ANN001
    """Every SYNC WRITE the emulated bus saw addressed all 18 servos, inside the limits,
    at speeds 1..its speed cap (the default calibration's: CAP)."""
    cal = cal or Calibration()
    for sync in emu.syncs():
        assert sorted(sync) == list(range(1, 19))
        for servo_id, (goal, speed) in sync.items():
            low, high = cal.limits_of(servo_id)
            assert low <= goal <= high, (servo_id, goal)
            assert 1 <= speed <= cal.speed_cap, (servo_id, speed)
