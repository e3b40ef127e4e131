"""The playback plan shared by live playback and the CM-530 program.

A gait becomes a table of robot ticks, one row per step of ``step_ms``, all 18 servos,
plus the wait after each step in whole milliseconds (the waits of one cycle add up to
the gait's period rounded to 1 ms). The move to the first pose ("ramp") gives each
servo a moving speed proportional to its distance, so all arrive together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evogait.gait import Gait
from evogait.hardware.calibration import (
    TICKS_PER_S_PER_SPEED_UNIT,
    Calibration,
    describe_servo,
)
from evogait.hardware.errors import HardwareError, LimitError
from evogait.robot.constants import SERVO_IDS

DEFAULT_STEP_MS = 24  # three 8 ms ticks of the Robotis motion engine
MAX_STEPS = 4096  # rows of the table (the CM-530 program keeps it in flash)
RAMP_SETTLE_MS = 500  # wait after the ramp's computed travel time
# ticks/s per speed unit x 1000, the integer the C program uses for the ramp time
TICKS_PER_S_PER_SPEED_UNIT_X1000 = round(TICKS_PER_S_PER_SPEED_UNIT * 1000)


@dataclass(frozen=True, eq=False)
class GaitPlan:
    """A gait sampled for the robot.

    Attributes:
      ticks: (num_steps, 18) int robot ticks, ID order; row j is sent at times_s[j].
      delays_ms: (num_steps,) int wait after sending row j, in ms.
      times_s: (num_steps,) time of row j within the cycle, in s.
      speed: moving speed sent with every gait row (1..speed cap).
      calibration: the calibration used (limits, ramp speed).
      period_s: the gait's period in s.
      num_clamped: number of (row, servo) values clipped by --clamp.
    """

    ticks: np.ndarray
    delays_ms: np.ndarray
    times_s: np.ndarray
    speed: int
    calibration: Calibration
    period_s: float
    num_clamped: int = 0

    @property
    def num_steps(self) -> int:
        """Rows of the table."""
        return int(self.ticks.shape[0])

    @property
    def start_pose(self) -> np.ndarray:
        """(18,) ticks of the first row."""
        return self.ticks[0]


def step_delays_ms(period_s: float, step_ms: float) -> np.ndarray:
    """Whole-millisecond waits of one cycle cut into steps of about ``step_ms``.

    Args:
      period_s: cycle duration in s.
      step_ms: wanted step in ms.

    Returns:
      (num_steps,) int delays summing to round(period_s * 1000).
    """
    if not step_ms > 0:
        raise HardwareError(f"--step-ms must be positive, got {step_ms}")
    period_ms = period_s * 1000.0
    num_steps = max(1, math.floor(period_ms / step_ms + 0.5))
    if num_steps > MAX_STEPS:
        raise HardwareError(
            f"a {period_s:g} s gait at {step_ms:g} ms per step needs {num_steps} steps; "
            f"the most is {MAX_STEPS}: raise --step-ms"
        )
    edges = np.floor(np.arange(num_steps + 1) * period_ms / num_steps + 0.5).astype(int)
    delays = np.diff(edges)
    if (delays < 1).any():
        raise HardwareError(f"--step-ms {step_ms:g} is below 1 ms per step")
    return delays


def make_plan(
    gait: Gait,
    calibration: Calibration,
    speed: int | None = None,
    step_ms: float = DEFAULT_STEP_MS,
    clamp: bool = False,
) -> GaitPlan:
    """Sample a gait into robot ticks and check it against the calibration's limits.

    Args:
      gait: any gait; all 18 servos are commanded (held and ready-pose ones too).
      calibration: the robot's calibration.
      speed: moving speed of the gait rows; None means the calibration's speed cap.
      step_ms: wanted time between rows in ms.
      clamp: clip targets into the limits instead of refusing the gait.

    Returns:
      The plan. Raises LimitError with one line naming the servo and the time, or
      HardwareError for a bad speed.
    """
    speed = calibration.speed_cap if speed is None else int(speed)
    check_speed(speed, calibration)
    delays = step_delays_ms(gait.period_s, step_ms)
    num_steps = len(delays)
    times_s = np.arange(num_steps) * gait.period_s / num_steps
    raw = np.floor(calibration.to_ticks(gait.joint_targets(times_s)) + 0.5)
    lower, upper = np.asarray(calibration.lower), np.asarray(calibration.upper)
    outside = (raw < lower) | (raw > upper)
    num_clamped = int(outside.sum())
    if num_clamped and not clamp:
        row, col = (int(v) for v in np.argwhere(outside)[0])
        servo_id = SERVO_IDS[col]
        raise LimitError(
            f"{describe_servo(servo_id)} leaves its limits at t = {times_s[row]:.3f} s "
            f"(phase {times_s[row] / gait.period_s:.3f}, step {row} of {num_steps}): "
            f"{raw[row, col]:.0f} ticks is outside {lower[col]}..{upper[col]} "
            f"({calibration.source}); pass --clamp to clip the gait to the limits"
        )
    ticks = np.clip(raw, lower, upper).astype(int)
    return GaitPlan(
        ticks=ticks,
        delays_ms=delays,
        times_s=times_s,
        speed=speed,
        calibration=calibration,
        period_s=float(gait.period_s),
        num_clamped=num_clamped,
    )


def check_speed(speed: int, calibration: Calibration) -> None:
    """Refuse a moving speed of 0 (unlimited on the AX-12) or above the speed cap."""
    if speed < 1:
        raise HardwareError(
            f"--speed must be at least 1 (0 means 'no speed limit' on the AX-12), got {speed}"
        )
    if speed > calibration.speed_cap:
        raise HardwareError(
            f"--speed {speed} exceeds the speed cap {calibration.speed_cap} "
            f"({calibration.source}); raise speed_cap in the calibration file to allow it"
        )


def speed_shortfall(plan: GaitPlan) -> str | None:
    """Describe the worst step where the moving speed is too low to follow the table.

    Args:
      plan: the plan.

    Returns:
      One line naming servo, step and the speed it would need, or None if it keeps up.
    """
    previous = np.roll(plan.ticks, 1, axis=0)
    gap_s = np.roll(plan.delays_ms, 1)[:, None] / 1000.0
    needed = np.ceil(np.abs(plan.ticks - previous) / gap_s / TICKS_PER_S_PER_SPEED_UNIT)
    row, col = np.unravel_index(int(np.argmax(needed)), needed.shape)
    if needed[row, col] <= plan.speed:
        return None
    return (
        f"{describe_servo(SERVO_IDS[col])} needs moving speed {needed[row, col]:.0f} to reach "
        f"step {row} in time but the gait runs at {plan.speed}: it will lag behind the table"
    )


def ramp_speeds(present: np.ndarray, target: np.ndarray, ramp_speed: int) -> np.ndarray:
    """Per-servo moving speeds so that every servo arrives at ``target`` together.

    Integer arithmetic, the same as the CM-530 program's: speed_i = round(ramp_speed *
    d_i / d_max), at least 1 (0 would mean unlimited speed).

    Args:
      present: (18,) present ticks.
      target: (18,) ticks of the first pose.
      ramp_speed: moving speed of the servo that travels farthest.

    Returns:
      (18,) int speeds in 1..ramp_speed.
    """
    distance = np.abs(np.asarray(target, dtype=int) - np.asarray(present, dtype=int))
    d_max = int(distance.max())
    if d_max == 0:
        return np.full(len(distance), ramp_speed, dtype=int)
    speeds = (ramp_speed * distance + d_max // 2) // d_max
    return np.maximum(speeds, 1).astype(int)


def ramp_duration_ms(present: np.ndarray, target: np.ndarray, ramp_speed: int) -> int:
    """Travel time of the ramp in ms (farthest servo at ramp_speed), without settling."""
    distance = np.abs(np.asarray(target, dtype=int) - np.asarray(present, dtype=int))
    d_max = int(distance.max())
    return (d_max * 1_000_000) // (ramp_speed * TICKS_PER_S_PER_SPEED_UNIT_X1000)
