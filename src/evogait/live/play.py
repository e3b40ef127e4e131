"""Playing a gait on the live robot: preflight, ramp to the first pose, play, torque off.

Safety rules (on top of the bounded waits of ``evogait.live.bus``):

- every servo of the robot (Type A: all 18) must answer a ping first (the missing ones
  are named);
- every servo's own angle-limit registers (6/8) must admit the whole gait;
- the robot moves from its present pose to the gait's first pose slowly (ramp speed),
  every servo arriving together, and must get there;
- goals never leave the calibration's limits, speeds never exceed the speed cap and
  are never 0 (0 would mean full speed): the whole plan passes ``check_plan`` before
  the first packet, and every sync write passes ``check_commands`` again;
- a Ctrl-C during the preflight stops before the first motion command;
- while a gait plays, every servo is read back at least once in every
  ``HEALTH_INTERVAL_S`` (``evogait.live.health``); an alarm on any servo ends playback;
- torque goes off on all servos (0 to address 24) on Ctrl-C, on any error and at the
  end, unless asked to hold;
- the ramp is awaited at most 1.5 x its travel time + 2 s; a servo that stops answering
  ends playback with one line of error, torque switched off.

Recording (``evogait record``) is playback with a ``PlaybackObserver``: it is told of
every gait row sent and is handed the waits between rows, in which it may read servos;
it never sends motion commands and must return by the time the next row is due.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from evogait.live.bus import Bus
from evogait.live.errors import PlaybackInterruptedError, ServoError
from evogait.live.health import HealthMonitor, check_status
from evogait.live.registers import ADDR_PRESENT_POSITION
from evogait.transfer.errors import HardwareError
from evogait.transfer.playback import (
    GaitPlan,
    check_plan,
    ramp_duration_ms,
    ramp_speeds,
)

RAMP_TOLERANCE_TICKS = 20  # how close the ramp must get (gravity load leaves an error)
RAMP_POLL_S = 0.1


@dataclass
class PlaybackReport:
    """What play_gait did (for messages and tests)."""

    present: np.ndarray
    ramp_speeds: np.ndarray
    ramp_s: float
    cycles_done: int = 0
    steps_sent: int = 0
    max_late_ms: float = 0.0
    torque_off: bool = False


class PlaybackObserver:
    """What playback tells a recorder, and the waits it hands over; this base class only
    sleeps (plain ``play``).

    ``wait_until`` must return by ``deadline`` (monotonic s) and must not send motion
    commands; an exception it raises stops playback (torque off, as for any error).
    """

    def before_gait(self, bus: Bus, plan: GaitPlan) -> None:
        """After the ramp and the settling pause, just before the first gait row."""

    def sent(self, row: int, ticks: np.ndarray, t: float) -> None:
        """Gait row ``row`` (of the plan) was sent; ``t`` = time.monotonic() after it."""

    def wait_until(self, deadline: float, next_row: int | None, stop: threading.Event) -> None:
        """Use the time until ``deadline``; ``next_row``: the row due then (None: end)."""
        delay = deadline - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def _interrupted_before_moving() -> PlaybackInterruptedError:
    return PlaybackInterruptedError(
        "interrupted before the first motion command: the robot did not move"
    )


def _stop_check(stop: threading.Event | None) -> None:
    if stop is not None and stop.is_set():
        raise _interrupted_before_moving()


def preflight(bus: Bus, plan: GaitPlan, stop: threading.Event | None = None) -> np.ndarray:
    """Ping every servo of the plan's robot, check their angle-limit registers, read the
    present pose.

    Sends no motion command. A set ``stop`` (Ctrl-C) ends it between exchanges with
    PlaybackInterruptedError.

    Returns:
      (num_servos,) present ticks. Raises ServoError naming the servos at fault.
    """
    robot = plan.robot
    missing = []
    for servo_id in robot.servo_ids:
        _stop_check(stop)
        if not bus.ping(servo_id):
            missing.append(servo_id)
    if missing:
        raise ServoError(
            f"servo(s) {', '.join(map(str, missing))} do not answer on {bus.port_name} at "
            f"{bus.baud} bps: check cables, battery and IDs (all of {robot.id_text} must answer)"
        )
    _stop_check(stop)
    registers = bus.read_angle_limits(robot.servo_ids)
    _stop_check(stop)
    low, high = plan.ticks.min(axis=0), plan.ticks.max(axis=0)
    for i, servo_id in enumerate(robot.servo_ids):
        cw, ccw = registers[i]
        if cw == 0 and ccw == 0:
            raise ServoError(f"{bus.describe(servo_id)} is in wheel mode (angle limits 0/0)")
        if low[i] < cw or high[i] > ccw:
            raise ServoError(
                f"{bus.describe(servo_id)}: the gait needs {low[i]}..{high[i]} but its angle "
                f"limit registers (6/8) allow {cw}..{ccw}"
            )
    present = bus.read_positions(robot.servo_ids)
    _stop_check(stop)
    return present


def ramp_to_start(
    bus: Bus, plan: GaitPlan, present: np.ndarray, stop: threading.Event
) -> tuple[np.ndarray, float]:
    """Move slowly from ``present`` to the plan's first row and wait until it is reached.

    Returns:
      (speeds sent, seconds it took). Raises ServoError if a servo does not get there.
    """
    target = plan.start_pose
    ramp_speed = plan.calibration.ramp_speed
    speeds = ramp_speeds(present, target, ramp_speed)
    _stop_check(stop)  # the last moment before the first motion command
    bus.sync_write(target, speeds, calibration=plan.calibration, time_s=float(plan.times_s[0]))
    travel_s = ramp_duration_ms(present, target, ramp_speed) / 1000.0  # whole ms: finite
    start = time.monotonic()
    deadline = start + 1.5 * travel_s + 2.0
    servo_ids = plan.robot.servo_ids
    # Bounded: each poll is a sleep and len(servo_ids) bounded reads, and the loop ends
    # (or raises) at the first poll past the deadline.
    while not stop.is_set():
        time.sleep(RAMP_POLL_S)
        now_pose = np.empty(len(servo_ids), dtype=int)
        for i, servo_id in enumerate(servo_ids):
            now_pose[i], error = bus.read_word(servo_id, ADDR_PRESENT_POSITION)
            check_status(bus, servo_id, error, "while moving to the first pose")
        off = np.abs(now_pose - target)
        if off.max() <= RAMP_TOLERANCE_TICKS:
            break
        if time.monotonic() > deadline:
            i = int(np.argmax(off))
            raise ServoError(
                f"{bus.describe(servo_ids[i])} did not reach the first pose within "
                f"{deadline - start:.1f} s (at {now_pose[i]}, goal {target[i]}): is it blocked?"
            )
    return speeds, time.monotonic() - start


def play_gait(
    bus: Bus,
    plan: GaitPlan,
    cycles: int = 1,
    hold: bool = False,
    stop: threading.Event | None = None,
    log_fn: Callable[[str], None] | None = None,
    observer: PlaybackObserver | None = None,
) -> PlaybackReport:
    """Play a plan on the robot with every safety rule of this module.

    Args:
      bus: an open Bus.
      plan: the gait's plan (make_plan).
      cycles: gait cycles to play; 0 = until ``stop`` is set.
      hold: keep torque on at the normal end (torque goes off on errors regardless).
      stop: set it (e.g. from a SIGINT handler) to stop; torque then goes off and
        PlaybackInterruptedError is raised.
      log_fn: receives one line per phase.
      observer: told of every gait row sent, handed the waits between rows (recording);
        None = sleep.

    Returns:
      A PlaybackReport. Raises ServoError, ConnectionLostError or PlaybackInterruptedError, after
      switching torque off (or saying that it could not). A plan that fails
      check_plan raises LimitError, a plan of another robot than the bus' HardwareError,
      before any packet is sent.
    """
    check_plan(plan)  # before the first packet: nothing on the bus if it fails
    if plan.robot is not bus.robot:
        raise HardwareError(
            f"the plan is for robot {plan.robot.name}, the bus on {bus.port_name} for "
            f"{bus.robot.name}; nothing was sent"
        )
    stop = stop or threading.Event()
    log = log_fn or (lambda line: None)
    report: PlaybackReport | None = None
    finished = False
    try:
        present = preflight(bus, plan, stop)
        log(
            f"all {plan.robot.num_servos} servos answer on {bus.port_name}; "
            "moving slowly to the first pose"
        )
        speeds, ramp_s = ramp_to_start(bus, plan, present, stop)
        report = PlaybackReport(present=present, ramp_speeds=speeds, ramp_s=ramp_s)
        if not stop.is_set():
            time.sleep(0.5)  # let the robot settle on the first pose
            what = "until Ctrl-C" if cycles == 0 else f"{cycles} cycle(s)"
            log(
                f"playing {what} of {plan.period_s:.3f} s: {plan.num_steps} steps, "
                f"moving speed {plan.speed}"
            )
            observer = observer or PlaybackObserver()
            observer.before_gait(bus, plan)
            _cycle(bus, plan, cycles, stop, report, observer)
        if stop.is_set():
            raise PlaybackInterruptedError("interrupted: gait stopped")
        finished = True
        return report
    except BaseException as error:
        if isinstance(error, KeyboardInterrupt):
            error = PlaybackInterruptedError("interrupted: gait stopped")
        if isinstance(error, HardwareError):
            raise type(error)(str(error) + torque_off_note(bus)) from None
        torque_off_note(bus)
        raise
    finally:
        if finished:
            if hold:
                log("done; holding the last pose (torque on)")
            else:
                failed = bus.torque_off()
                report.torque_off = not failed  # type: ignore[union-attr]
                if failed:
                    raise ServoError(
                        f"gait done, but torque could not be switched off on servo(s) "
                        f"{', '.join(map(str, failed))}: switch the robot's power off"
                    )
                log("done; torque off on all servos")


def torque_off_note(bus: Bus) -> str:
    """Switch torque off after an error; the clause saying how that went, for the message."""
    if bus.lost:
        return "; torque could not be switched off (port lost): switch the robot's power off"
    failed = bus.torque_off()
    if bus.lost:
        return "; torque could not be switched off (port lost): switch the robot's power off"
    if failed:
        return (
            f"; torque is off except on servo(s) {', '.join(map(str, failed))}, which did not "
            "answer: switch the robot's power off"
        )
    return "; torque is off on all servos"


def _cycle(
    bus: Bus,
    plan: GaitPlan,
    cycles: int,
    stop: threading.Event,
    report: PlaybackReport,
    observer: PlaybackObserver,
) -> None:
    servo_ids = plan.robot.servo_ids
    speeds = np.full(len(servo_ids), plan.speed, dtype=int)
    offsets_s = np.concatenate([[0.0], np.cumsum(plan.delays_ms)[:-1]]) / 1000.0
    health = HealthMonitor(bus)
    start = time.monotonic()
    cycle = 0
    while cycles == 0 or cycle < cycles:
        cycle_start = start + cycle * float(plan.delays_ms.sum()) / 1000.0
        during = f"cycle {cycle + 1}"
        for row in range(plan.num_steps):
            if stop.is_set():
                return
            due = cycle_start + offsets_s[row]
            if time.monotonic() < due:
                health.wait_until(
                    due, during, stop, lambda until, row=row: observer.wait_until(until, row, stop)
                )
                if stop.is_set():
                    return
            lag = time.monotonic() - due
            if lag < 0:
                time.sleep(-lag)
            report.max_late_ms = max(report.max_late_ms, lag * 1000.0)
            bus.sync_write(
                plan.ticks[row], speeds, calibration=plan.calibration, time_s=plan.times_s[row]
            )
            observer.sent(row, plan.ticks[row], time.monotonic())
            report.steps_sent += 1
            health.check(during)  # every servo within HEALTH_INTERVAL_S (HealthMonitor)
        cycle += 1
        report.cycles_done = cycle
    # Wait out the last step so the final pose is reached before torque goes off.
    end = start + cycle * float(plan.delays_ms.sum()) / 1000.0
    health.wait_until(
        end, f"cycle {cycle}", stop, lambda until: observer.wait_until(until, None, stop)
    )
