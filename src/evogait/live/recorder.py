"""Recording a robot while it plays: reads between the goal rows of live playback.

``record_gait`` and ``record_step_test`` run ``play_gait`` (every safety rule of
``evogait play``: ping, angle-limit registers, slow ramp, limits and speed cap checked on
every sync write, torque off at the end / on errors / on Ctrl-C) with a ``Recorder`` as
its observer. The recorder logs each goal row sent and, in the waits between rows,
reads the sampled servos; it never sends motion commands.

Read plan. The AX-12 has no bulk read, and on a real bus a request/response pair costs
far more than its bytes (USB latency timer, the servo's return delay at address 5: 500 us
by default; 1 byte at 1 Mbps is 10 us). So one READ of 7 bytes from address 36 per
sampled servo gives position (36), speed (38), load (40) and voltage (42) at once; the
sampled servos are read round-robin, one full sample = one READ per sampled servo. A
read starts only if, at the slowest of the last 32 reads plus a margin, it ends before the
next row is due: the gait keeps play's schedule. A compliance-slope write of the step
test is done in the wait before its row the same way.

Measured full-sample rates (emulated bus on a pseudo-terminal, 1 Mbps, --latency-ms 16,
the small test gait of 24 ms rows, a 2-core machine shared with other jobs; three runs of
``tests/hardware/sample_rate.py``): 18 servos 190-230 full samples/s, 12 servos
260-490/s, 1 servo 2,900-4,600/s (0.1-0.3 ms per read). A pseudo-terminal is not a real
bus: on a USB2Dynamixel/U2D2 each exchange is dominated by the USB latency timer (16 ms
by default; set it to 1 ms) and the servos' return delay (address 5, default 500 us), so
expect roughly 1-2 ms per read at best, i.e. some 40-80 full samples/s for 12 servos.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from evogait.live.bus import Bus
from evogait.live.errors import ServoError
from evogait.live.play import PlaybackObserver, PlaybackReport, play_gait
from evogait.live.registers import (
    ADDR_CW_SLOPE,
    ADDR_PRESENT_POSITION,
    COMPLIANCE_SLOPES,
    describe_error_bits,
)
from evogait.recording import Recording
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import GaitPlan, check_plan

SAMPLE_BYTES = 7
"""One READ of addresses 36..42: position, speed, load (2 bytes each), voltage (1 byte)."""
STEP_SLOPES = (16, 32, 64)
DEFAULT_SLOPE = 32
MARGIN_S = 0.001
"""Spare time left before a due goal row when deciding whether a read still fits."""
TIMING_READS = 4
"""Timed reads per sampled servo (at most 12 in all) before the first row: the first
estimate of a read's duration."""
AMPLITUDE_RANGE = (1, 50)
STEPS_RANGE = (1, 20)


def signed(word: int) -> int:
    """Present speed / load: magnitude in bits 0-9, bit 10 set = the CW direction (-)."""
    magnitude = word & 0x3FF
    return -magnitude if word & 0x400 else magnitude


def decode_sample(data: Sequence[int]) -> tuple[int, int, int, float]:
    """(position ticks, signed speed, signed load, volts) of a READ of 36..42."""
    position = data[0] | data[1] << 8
    speed = signed(data[2] | data[3] << 8)
    load = signed(data[4] | data[5] << 8)
    return position, speed, load, data[6] / 10.0


@dataclass
class Recorder(PlaybackObserver):
    """Logs the goal rows sent and reads ``sampled_ids`` in the waits between them.

    Args:
      bus: the open bus playback uses.
      sampled_ids: servos to read, round-robin.
      row_slopes: compliance slope per plan row to write to ``slope_id`` before that
        row (step test); None = leave the slopes alone and record the present one.
      slope_id: the servo whose slope ``row_slopes`` sets.
    """

    bus: Bus
    sampled_ids: tuple[int, ...]
    row_slopes: Sequence[int] | None = None
    slope_id: int | None = None
    goal_t: list[float] = field(default_factory=list)
    goal_rows: list[list[int]] = field(default_factory=list)
    goal_slope: list[int] = field(default_factory=list)
    rows: list[list[tuple[float, int, int, int, float]]] = field(default_factory=list)
    slopes_written: list[int] = field(default_factory=list)
    present_slopes: dict[int, tuple[int, int]] = field(default_factory=dict)
    t0: float | None = None
    _partial: list[tuple[float, int, int, int, float]] = field(default_factory=list)
    _durations: collections.deque = field(default_factory=lambda: collections.deque(maxlen=32))
    _slope: int = DEFAULT_SLOPE
    _next: int = 0

    # ------------------------------------------------------------ observer
    def before_gait(self, bus: Bus, plan: GaitPlan) -> None:
        """Read the present slopes, time a few reads, set the first row's slope."""
        for servo_id in self.sampled_ids:
            data, _ = bus.read(servo_id, ADDR_CW_SLOPE, 2)
            self.present_slopes[servo_id] = (data[0], data[1])
        cw = [s[0] for s in self.present_slopes.values()]
        self._slope = max(set(cw), key=cw.count)
        if self._slope not in COMPLIANCE_SLOPES:
            self._slope = DEFAULT_SLOPE  # an odd value acts as the next representative
        for k in range(min(12, TIMING_READS * len(self.sampled_ids))):
            self._read(self.sampled_ids[k % len(self.sampled_ids)], keep=False)
        if self.row_slopes is not None:
            self._set_slope(self.row_slopes[0])

    def sent(self, row: int, ticks: np.ndarray, t: float) -> None:
        if self.t0 is None:
            self.t0 = t
        self.goal_t.append(t)
        self.goal_rows.append([int(v) for v in ticks])
        self.goal_slope.append(self._slope)

    def wait_until(self, deadline: float, next_row: int | None, stop: threading.Event) -> None:
        if (
            self.row_slopes is not None
            and next_row is not None
            and self.row_slopes[next_row] != self._slope
            and self._fits(deadline)
        ):
            self._set_slope(self.row_slopes[next_row])
        num_read = 0
        while self.t0 is not None and not stop.is_set() and self._fits(deadline):
            self._read(self.sampled_ids[self._next])
            self._next = (self._next + 1) % len(self.sampled_ids)
            num_read += 1
        if num_read == 0 and self.t0 is not None and self._durations:
            # A gap with no read forgets the oldest timing: estimates learnt from a few
            # slow reads (a busy moment) expire after 32 such gaps, instead of keeping
            # every later read from fitting, and so from ever correcting them.
            self._durations.popleft()
        delay = deadline - time.monotonic()
        if delay > 0 and not stop.is_set():
            time.sleep(delay)

    # ------------------------------------------------------------ reads
    def _fits(self, deadline: float) -> bool:
        # 1.5 x the 90th percentile of the last 32 reads: slow adapters (a 16 ms USB
        # latency timer) are learnt at once, while one read delayed by the OS does not
        # stop the sampling (a plain maximum would, as no read then fits to replace it).
        cost = 1.5 * float(np.percentile(self._durations, 90)) if self._durations else 0.004
        return time.monotonic() + cost + MARGIN_S <= deadline

    def _read(self, servo_id: int, keep: bool = True) -> None:
        start = time.monotonic()
        try:
            # one retry, as play's reads: a lost status packet costs its timeout
            # (2 x latency + 2 ms) and may delay the next row by that much
            data, error = self.bus.read(servo_id, ADDR_PRESENT_POSITION, SAMPLE_BYTES, retries=1)
        except ServoError:
            raise ServoError(
                f"{self.bus.describe(servo_id)} stopped answering during the recording "
                "(power or cable lost?)"
            ) from None
        end = time.monotonic()
        self._durations.append(end - start)
        if error:
            raise ServoError(
                f"{self.bus.describe(servo_id)} reports {describe_error_bits(error)} "
                "during the recording"
            )
        if not keep:
            return
        self._partial.append((end, *decode_sample(data)))
        if len(self._partial) == len(self.sampled_ids):
            self.rows.append(self._partial)
            self._partial = []

    def _set_slope(self, slope: int) -> None:
        start = time.monotonic()
        self.bus.write_compliance_slope(self.slope_id, slope)  # type: ignore[arg-type]
        self._durations.append(time.monotonic() - start)
        self._slope = slope
        self.slopes_written.append(slope)

    def restore_slope(self) -> None:
        """Write the default slope 32 back to the step test's joint (if it was changed)."""
        if self.slopes_written and self.slope_id is not None and not self.bus.lost:
            self.bus.write_compliance_slope(self.slope_id, DEFAULT_SLOPE)
            self.slopes_written.append(DEFAULT_SLOPE)

    # ------------------------------------------------------------ result
    def recording(
        self,
        plan: GaitPlan,
        kind: str,
        mass_kg: float | None,
        settings: dict[str, Any],
    ) -> Recording | None:
        """The complete samples so far as a Recording; None if there is no goal row or
        no full sample yet."""
        if self.t0 is None or not self.rows:
            return None
        samples = np.asarray([[list(read) for read in row] for row in self.rows], dtype=float)
        return Recording(
            robot=plan.robot.name,
            kind=kind,
            servo_ids=plan.robot.servo_ids,
            sampled_ids=self.sampled_ids,
            goal_t_s=np.asarray(self.goal_t) - self.t0,
            goal_ticks=np.asarray(self.goal_rows, dtype=int),
            goal_slope=np.asarray(self.goal_slope, dtype=int),
            sample_t_s=samples[:, :, 0] - self.t0,
            position_ticks=samples[:, :, 1].astype(int),
            speed=samples[:, :, 2].astype(int),
            load=samples[:, :, 3].astype(int),
            voltage_v=samples[:, :, 4],
            mass_kg=mass_kg,
            calibration=plan.calibration.to_dict(),
            settings={
                **settings,
                "read_plan": f"one READ of {SAMPLE_BYTES} bytes from address 36 per sampled "
                "servo, round-robin, in the waits between goal rows",
                "present_slopes": {str(k): list(v) for k, v in self.present_slopes.items()},
                "slopes_written": list(self.slopes_written),
            },
        )


def moving_ids(plan: GaitPlan) -> tuple[int, ...]:
    """The servos whose goal changes during the plan (all of them if none does)."""
    moving = np.ptp(plan.ticks, axis=0) > 0
    ids = tuple(sid for sid, m in zip(plan.robot.servo_ids, moving, strict=True) if m)
    return ids or plan.robot.servo_ids


def step_test_plan(
    calibration: Calibration,
    joint: int,
    amplitude: int = 10,
    steps: int = 3,
    hold_ms: int = 400,
) -> tuple[GaitPlan, list[int]]:
    """The step test as a plan: every servo holds the ready pose; for each slope of
    STEP_SLOPES, one row at rest, then ``steps`` times +amplitude, rest, -amplitude,
    rest on ``joint``, each row held ``hold_ms``; and the slope of each row.

    Raises LimitError (one line) if ``joint``, ``amplitude`` or ``steps`` is out of
    range or a step leaves the calibration's limits.
    """
    spec = calibration.spec
    if joint not in spec.servo_ids:
        raise LimitError(f"--joint {joint} is not a servo of {spec.name} ({spec.id_text})")
    low, high = AMPLITUDE_RANGE
    if not low <= amplitude <= high:
        raise LimitError(f"--amplitude must be {low}..{high} ticks, got {amplitude}")
    if not STEPS_RANGE[0] <= steps <= STEPS_RANGE[1]:
        raise LimitError(f"--steps must be {STEPS_RANGE[0]}..{STEPS_RANGE[1]}, got {steps}")
    ready_rad = Calibration(robot=spec.name).to_rad(np.asarray(spec.ready_pose_ticks, float))
    base = np.floor(calibration.to_ticks(ready_rad) + 0.5).astype(int)
    (col,) = spec.index([joint])
    lower, upper = calibration.limits_of(joint)
    if not (lower <= base[col] - amplitude and base[col] + amplitude <= upper):
        raise LimitError(
            f"{spec.joint_names[col]} (servo {joint}): ready pose {base[col]} +- {amplitude} "
            f"leaves the calibration's limits {lower}..{upper} ({calibration.source})"
        )
    offsets = [0] + [amplitude, 0, -amplitude, 0] * steps
    rows, slopes = [], []
    for slope in STEP_SLOPES:
        for offset in offsets:
            row = base.copy()
            row[col] += offset
            rows.append(row)
            slopes.append(slope)
    ticks = np.asarray(rows, dtype=int)
    delays = np.full(len(rows), int(hold_ms), dtype=int)
    plan = GaitPlan(
        ticks=ticks,
        delays_ms=delays,
        times_s=np.arange(len(rows)) * hold_ms / 1000.0,
        speed=calibration.speed_cap,
        calibration=calibration,
        period_s=len(rows) * hold_ms / 1000.0,
    )
    check_plan(plan)
    return plan, slopes


def record(
    bus: Bus,
    plan: GaitPlan,
    recorder: Recorder,
    save_fn: Callable[[Recorder], str],
    cycles: int = 1,
    stop: threading.Event | None = None,
    log_fn: Callable[[str], None] | None = None,
) -> PlaybackReport:
    """Play ``plan`` with ``recorder`` observing; ``save_fn(recorder)`` (returns a line
    saying what it wrote, raises HardwareError if it cannot) runs at the end and also
    after an error or Ctrl-C (torque is off by then); the error then goes on with both
    lines appended.

    The step test's slope is restored to 32 before saving, whatever happened.
    """
    try:
        report = play_gait(bus, plan, cycles=cycles, stop=stop, log_fn=log_fn, observer=recorder)
    except BaseException as error:
        notes = [str(error)]
        try:
            recorder.restore_slope()
        except HardwareError as restore_error:
            notes.append(f"compliance slope not restored: {restore_error}")
        try:
            notes.append(save_fn(recorder))
        except HardwareError as save_error:
            notes.append(str(save_error))
        if isinstance(error, HardwareError):
            raise type(error)("; ".join(notes)) from None
        raise
    recorder.restore_slope()
    save_fn(recorder)
    return report
