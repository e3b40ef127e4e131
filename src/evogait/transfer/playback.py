"""The playback plan shared by live playback and the CM-530 program.

A gait becomes a table of robot ticks, one row per step of ``step_ms``, every servo of
the gait's robot (the calibration's, which must be the same robot),
plus the wait after each step in whole milliseconds (the waits of one cycle add up to
the gait's period rounded to 1 ms). The move to the first pose ("ramp") gives each
servo a moving speed proportional to its distance, so all arrive together.

``check_commands`` is the one gate every servo command passes, on every path (the
plan, the CM-530 table, the .mtn writer, each live sync write): non-finite or
fractional goals, goals outside the limits and speeds outside 1..speed cap are refused
with one line naming the servo and the time, before anything is written or sent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from evogait.gait import Gait
from evogait.robot import default_robot
from evogait.robot.spec import RobotSpec
from evogait.transfer.calibration import (
    SPEED_MAX,
    TICKS_PER_S_PER_SPEED_UNIT,
    Calibration,
    describe_servo,
)
from evogait.transfer.errors import HardwareError, LimitError
from evogait.units import TICKS_MAX

DEFAULT_STEP_MS = 24  # three 8 ms ticks of the Robotis motion engine
MAX_STEPS = 4096  # rows of the table (the CM-530 program keeps it in flash)
RAMP_SETTLE_MS = 500  # wait after the ramp's computed travel time
MAX_PERIOD_S = 300.0  # a gait cycle (or motion loop) longer than 5 minutes is refused
# ticks/s per speed unit x 1000, the integer the C program uses for the ramp time
TICKS_PER_S_PER_SPEED_UNIT_X1000 = round(TICKS_PER_S_PER_SPEED_UNIT * 1000)


@dataclass(frozen=True, eq=False)
class GaitPlan:
    """A gait sampled for the robot.

    Attributes:
      ticks: (num_steps, num_servos) int robot ticks, the robot's servo order; row j is
        sent at times_s[j].
      delays_ms: (num_steps,) int wait after sending row j, in ms.
      times_s: (num_steps,) time of row j within the cycle, in s.
      speed: moving speed sent with every gait row (1..speed cap).
      calibration: the calibration used (robot, limits, ramp speed).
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
        """(num_servos,) ticks of the first row."""
        return self.ticks[0]

    @property
    def robot(self) -> RobotSpec:
        """The robot the plan is for (its calibration's): servo IDs of the columns, names."""
        return self.calibration.spec


def step_delays_ms(period_s: float, step_ms: float) -> np.ndarray:
    """Whole-millisecond waits of one cycle cut into steps of about ``step_ms``.

    Args:
      period_s: cycle duration in s.
      step_ms: wanted step in ms.

    Returns:
      (num_steps,) int delays summing to round(period_s * 1000).
    """
    if not step_ms > 0:
        raise HardwareError(f"`step_ms` must be positive, got {step_ms}")
    period_ms = period_s * 1000.0
    num_steps = max(1, math.floor(period_ms / step_ms + 0.5))
    if num_steps > MAX_STEPS:
        raise HardwareError(
            f"a {period_s:g} s gait at {step_ms:g} ms per step needs {num_steps} steps; "
            f"the most is {MAX_STEPS}: raise `step_ms`"
        )
    edges = np.floor(np.arange(num_steps + 1) * period_ms / num_steps + 0.5).astype(int)
    delays = np.diff(edges)
    if (delays < 1).any():
        raise HardwareError(f"`step_ms` {step_ms:g} is below 1 ms per step")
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
      gait: any gait; all its robot's servos are commanded (held and ready-pose ones too).
      calibration: the calibration of the gait's robot (another robot's is refused).
      speed: moving speed of the gait rows; None means the calibration's speed cap.
      step_ms: wanted time between rows in ms.
      clamp: clip targets into the limits instead of refusing the gait (non-finite
        targets are refused regardless).

    Returns:
      The plan. Raises LimitError with one line naming the servo and the time,
      CalibrationError for a calibration of another robot, or HardwareError for a bad
      speed or period.
    """
    calibration.check_robot(gait.spec)
    speed = calibration.speed_cap if speed is None else int(speed)
    check_speed(speed, calibration)
    check_period(gait.period_s)
    delays = step_delays_ms(gait.period_s, step_ms)
    num_steps = len(delays)
    times_s = np.arange(num_steps) * gait.period_s / num_steps
    with np.errstate(all="ignore"):  # NaN/inf targets are reported by check_commands
        raw = np.floor(calibration.to_ticks(gait.joint_targets(times_s)) + 0.5)
    ticks, num_clamped = check_commands(
        raw, speed, calibration, times_s, period_s=gait.period_s, clamp=clamp, clamp_hint=True
    )
    return GaitPlan(
        ticks=ticks,
        delays_ms=delays,
        times_s=times_s,
        speed=speed,
        calibration=calibration,
        period_s=float(gait.period_s),
        num_clamped=num_clamped,
    )


def check_period(period_s: float) -> None:
    """Refuse a cycle that is not a finite duration of at most MAX_PERIOD_S."""
    if not (math.isfinite(period_s) and 0 < period_s <= MAX_PERIOD_S):
        raise HardwareError(
            f"the gait's period is {period_s:g} s; the most a cycle may last on the robot "
            f"is {MAX_PERIOD_S:g} s"
        )


def _ticks_text(value: float) -> str:
    return f"{value:.0f}" if abs(value) < 1e6 else f"{value:.3g}"


def check_commands(
    goals: np.ndarray,
    speeds: np.ndarray | float | None,
    calibration: Calibration | None,
    times_s: np.ndarray | None = None,
    *,
    ids: Sequence[int] | None = None,
    robot: RobotSpec | None = None,
    period_s: float | None = None,
    clamp: bool = False,
    clamp_hint: bool = False,
) -> tuple[np.ndarray, int]:
    """The safety gate of every servo command: goals and speeds that may be sent.

    Every path that produces servo commands (make_plan, the CM-530 table, the .mtn
    writer, each sync write of live playback) calls this before writing or sending
    anything, so no path relies on another having checked.

    Args:
      goals: (num_rows, len(ids)) or (len(ids),) goal positions in robot ticks.
      speeds: moving speed(s) broadcastable to goals, or None where the path sends
        none (.mtn: the Robotis motion engine sets the speeds).
      calibration: robot, limits and speed cap; None means the AX-12's whole range
        (0..1023, speeds 1..1023) on ``robot``.
      times_s: (num_rows,) time of each row within the cycle, for messages.
      ids: servo ID of each column; None = all of the robot's, in its order.
      robot: the robot when ``calibration`` is None (None: the default robot); with a
        calibration, its robot.
      period_s: the cycle's period, for the phase in messages.
      clamp: clip finite goals into the limits instead of refusing them.
      clamp_hint: say that --clamp would clip an out-of-limit goal.

    Returns:
      (int goals of the same shape as ``goals``, number of goals clipped). Raises
      LimitError naming servo and time for a non-finite, fractional or out-of-limit
      goal or a bad speed.
    """
    spec = calibration.spec if calibration is not None else (robot or default_robot())
    ids = spec.servo_ids if ids is None else tuple(ids)
    try:
        values = np.asarray(goals, dtype=float)
    except (TypeError, ValueError):
        raise LimitError("servo goals are not numbers; nothing was sent or written") from None
    single = values.ndim == 1
    values = np.atleast_2d(values)
    if values.ndim != 2 or values.shape[1] != len(ids):
        raise LimitError(
            f"servo goals have shape {values.shape}, expected one column per servo {list(ids)}"
        )
    num_rows = values.shape[0]
    times = None if times_s is None else np.broadcast_to(np.asarray(times_s, float), (num_rows,))

    def where(row: int) -> str:
        if times is None:
            return f"in command {row + 1} of {num_rows}"
        text = f"at t = {times[row]:.3f} s"
        if period_s:
            text += f" (phase {times[row] / period_s:.3f}, step {row} of {num_rows})"
        return text

    def servo(col: int) -> str:
        return describe_servo(ids[col], spec)

    def first(mask: np.ndarray) -> tuple[int, int]:
        row, col = (int(v) for v in np.argwhere(mask)[0])
        return row, col

    bad = ~np.isfinite(values)
    if bad.any():
        row, col = first(bad)
        raise LimitError(
            f"{servo(col)} has no valid target {where(row)}: the gait evaluates "
            f"to {values[row, col]} ticks there; nothing was sent or written"
        )
    bad = values != np.floor(values)
    if bad.any():
        row, col = first(bad)
        raise LimitError(
            f"{servo(col)} goal {values[row, col]!r} {where(row)} is not a whole "
            "number of ticks; nothing was sent or written"
        )
    if calibration is None:
        lower, upper = np.zeros(len(ids)), np.full(len(ids), TICKS_MAX)
        source, cap = "the AX-12's range", SPEED_MAX
    else:
        limits = np.asarray([calibration.limits_of(i) for i in ids], dtype=float)
        lower, upper = limits[:, 0], limits[:, 1]
        source, cap = calibration.source, calibration.speed_cap
    outside = (values < lower) | (values > upper)
    num_clamped = int(outside.sum())
    if num_clamped and not clamp:
        row, col = first(outside)
        hint = "; pass `clamp` to clip the gait to the limits" if clamp_hint else ""
        raise LimitError(
            f"{servo(col)} leaves its limits {where(row)}: "
            f"{_ticks_text(values[row, col])} ticks is outside {lower[col]:.0f}..{upper[col]:.0f}"
            f" ({source}){hint}"
        )
    if speeds is not None:
        try:
            rates = np.broadcast_to(np.asarray(speeds, dtype=float), values.shape)
        except (TypeError, ValueError):
            raise LimitError(
                f"moving speeds of shape {np.shape(speeds)} do not fit the goals {values.shape}"
            ) from None
        bad = ~np.isfinite(rates) | (rates != np.floor(rates)) | (rates < 1) | (rates > cap)
        if bad.any():
            row, col = first(bad)
            raise LimitError(
                f"{servo(col)} moving speed {rates[row, col]:g} {where(row)} is "
                f"outside 1..{cap} (speed cap, {source}; 0 would mean no speed limit); "
                "nothing was sent or written"
            )
    ticks = np.clip(values, lower, upper).astype(int)
    return (ticks[0] if single else ticks), num_clamped


def check_plan(plan: GaitPlan) -> None:
    """Check a whole plan through check_commands (goals, speed, waits), before any use.

    Raises LimitError or HardwareError; the CM-530 writer and live playback call it
    whatever made the plan.
    """
    ticks = np.asarray(plan.ticks)
    if ticks.ndim != 2 or ticks.shape[0] < 1:
        raise LimitError(
            f"the plan's table has shape {ticks.shape}; expected (steps, {plan.robot.num_servos})"
        )
    check_period(float(plan.period_s))
    check_commands(ticks, plan.speed, plan.calibration, plan.times_s, period_s=plan.period_s)
    delays = np.asarray(plan.delays_ms, dtype=float)
    if delays.shape != (ticks.shape[0],) or not (np.isfinite(delays) & (delays >= 1)).all():
        raise HardwareError("the plan's step waits must be one whole number >= 1 ms per step")
    if float(delays.sum()) > MAX_PERIOD_S * 1000.0:
        raise HardwareError(
            f"the plan's steps add up to {delays.sum() / 1000:g} s; the most is {MAX_PERIOD_S:g} s"
        )


def check_speed(speed: int, calibration: Calibration) -> None:
    """Refuse a moving speed of 0 (unlimited on the AX-12) or above the speed cap."""
    if speed < 1:
        raise HardwareError(
            f"`speed` must be at least 1 (0 means 'no speed limit' on the AX-12), got {speed}"
        )
    if speed > calibration.speed_cap:
        raise HardwareError(
            f"`speed` {speed} exceeds the speed cap {calibration.speed_cap} "
            f"({calibration.source}); raise speed_cap in the calibration file to allow it"
        )


def speed_shortfall(plan: GaitPlan) -> str | None:
    """Describe the worst step where the moving speed is too low to follow the table.

    Args:
      plan: the plan.

    Returns:
      One line naming servo, step and the speed it would need, or None if it keeps up.
    """
    gaps_s = np.roll(plan.delays_ms, 1) / 1000.0
    return keyframe_speed_shortfall(
        plan.ticks, gaps_s, plan.speed, f"but the gait runs at {plan.speed}", plan.robot
    )


def keyframe_speed_shortfall(
    ticks: np.ndarray, gaps_s: np.ndarray, speed: int, limit_text: str, robot: RobotSpec
) -> str | None:
    """The worst keyframe a servo at ``speed`` cannot reach in time (a looped table).

    Args:
      ticks: (num_steps, num_servos) goals, the robot's servo order; row 0 follows the
        last row (a loop).
      gaps_s: (num_steps,) time to reach row j from row j-1, in s.
      speed: the moving speed available.
      limit_text: what caps the speed, e.g. "but the gait runs at 400".
      robot: whose servos the columns are.

    Returns:
      One line naming servo, step and the speed it would need, or None.
    """
    ticks = np.asarray(ticks, dtype=float)
    previous = np.roll(ticks, 1, axis=0)
    gap_s = np.asarray(gaps_s, dtype=float)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        needed = np.ceil(np.abs(ticks - previous) / gap_s / TICKS_PER_S_PER_SPEED_UNIT)
    needed = np.where(np.isnan(needed), 0.0, needed)  # no move in no time
    row, col = np.unravel_index(int(np.argmax(needed)), needed.shape)
    if needed[row, col] <= speed:
        return None
    need = "an unlimited speed" if np.isinf(needed[row, col]) else f"{needed[row, col]:.0f}"
    return (
        f"{describe_servo(robot.servo_ids[col], robot)} needs moving speed {need} to reach "
        f"step {row} in time {limit_text}: it will lag behind the table"
    )


def ramp_speeds(present: np.ndarray, target: np.ndarray, ramp_speed: int) -> np.ndarray:
    """Per-servo moving speeds so that every servo arrives at ``target`` together.

    Integer arithmetic, the same as the CM-530 program's: speed_i = round(ramp_speed *
    d_i / d_max), at least 1 (0 would mean unlimited speed).

    Args:
      present: (num_servos,) present ticks.
      target: (num_servos,) ticks of the first pose.
      ramp_speed: moving speed of the servo that travels farthest.

    Returns:
      (num_servos,) int speeds in 1..ramp_speed.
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
