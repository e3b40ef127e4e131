"""Live steering: a steering set played over a USB2Dynamixel/U2D2 from buttons held.

The RC-100's buttons U, D, L, R map to a ``GaitSet``'s roles as on the CM-530 walking
program: U forward, D backward, L turn-left, R turn-right, D+L side-left, D+R side-right
(U+L, U+R turn, as the Premium programs do). A gait plays in the pieces of
``steer.pieces`` (entry ramp ready -> mean pose, fade_in, loop, fade_out, exit ramp to
ready). The keys are read at every cycle boundary: the same role plays ``loop`` again; a
change finishes the cycle, plays fade_out + exit, then the new role's entry + fade_in; a
release ends the exit with one ``rest`` row (the ready pose), where the robot stands
(keys read every ``IDLE_CYCLE_S``). A state held for N cycles plays fade_in + N-1 loops.

Keys: ``parse_keys`` ("up*4,left*2,down+left*3,none*2": each item a state held for N
readings, "none" released) or ``terminal_keys`` (a key latches the held state: a
terminal tells no releases):

    Up / w    U forward       Shift+Left / A    D+L side-left
    Down / s  D backward      Shift+Right / D   D+R side-right
    Left / a  L turn-left     space             release (stop walking)
    Right / d R turn-right    q, Ctrl-D         quit (end the walk, torque off)

``drive_robot`` keeps every rule of ``play`` (``live.play``): every row of every
role's pieces passes ``pieces.to_ticks`` (the safety gate) and ``check_plan`` before the
first packet; preflight, slow ramp to the ready pose; each sync write checked again, at
the speed (default: the calibration's cap); every servo read back at least once in every
``HEALTH_INTERVAL_S`` (0.5 s) of the drive, walking or standing (``health.HealthMonitor``),
an alarm on any one (overload, overheating, voltage, ...) ending the drive; torque off on
all servos at the end (quit, end of script), on Ctrl-C (``stop``) and on any error, whose
message is one line.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import os
import re
import select
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from evogait.errors import EvogaitError, InputError
from evogait.live.bus import Bus
from evogait.live.errors import PlaybackInterruptedError, ServoError
from evogait.live.health import HealthMonitor
from evogait.live.play import preflight, ramp_to_start, torque_off_note
from evogait.steer.gaitset import ROLES, GaitSet
from evogait.steer.pieces import PIECES, sample, set_pieces, to_ticks
from evogait.steer.timeline import ready_pose, speed_cap_rad_s
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import GaitPlan, check_plan, check_speed, keyframe_speed_shortfall

BUTTONS = ("up", "down", "left", "right")
"""The RC-100's U, D, L, R, in the order of their bit values 1, 2, 4, 8."""
ROLE_OF: dict[frozenset[str], str | None] = {
    frozenset(k.split("+")) if k else frozenset(): role
    for k, role in {
        "": None, "up": "forward", "down": "backward", "left": "turn-left",
        "right": "turn-right", "up+left": "turn-left", "up+right": "turn-right",
        "down+left": "side-left", "down+right": "side-right",
    }.items()
}  # fmt: skip
"""Held buttons -> the role they walk (None: released); other combinations are refused."""
REST = "rest"
"""The one row (the ready pose) sent where an exit ramp ends a walk."""
IDLE_CYCLE_S = 0.25
"""While no button is held: the wait between two readings of the keys (script: 'none')."""
SETTLE_S = 0.5  # pause on the ready pose after the ramp, as play's on its first pose
END_SETTLE_S = 0.2  # after the last row, before torque off: the servos get to the pose
STEP_MS_RANGE = (1.0, 250.0)  # allowed time between two rows in ms
MAX_SCRIPT_CYCLES = 100_000  # the most cycles a scripted sequence may hold buttons for
_POLL_S = 0.05  # longest sleep between two looks at ``stop``


# ------------------------------------------------------------------ keys
@dataclass(frozen=True)
class KeyState:
    """The buttons held: a combination of ``BUTTONS`` that ``ROLE_OF`` knows."""

    buttons: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        object.__setattr__(self, "buttons", frozenset(self.buttons))
        if self.buttons not in ROLE_OF:
            held = "+".join(b for b in BUTTONS if b in self.buttons)
            raise InputError(f"buttons {held} together steer nothing")

    @property
    def role(self) -> str | None:
        """The role these buttons walk, None when released."""
        return ROLE_OF[self.buttons]

    def __str__(self) -> str:
        return "+".join(b for b in BUTTONS if b in self.buttons) or "none"


def _state(*buttons: str) -> KeyState:
    return KeyState(frozenset(buttons))


RELEASED = KeyState()
_ITEM = re.compile(r"\s*([a-z]+(?:\s*\+\s*[a-z]+)*)\s*(?:\*\s*([0-9]+))?\s*")  # ASCII N


def parse_keys(text: str) -> list[KeyState]:
    """A scripted sequence, one KeyState per cycle: "up*4,left*2,down+left*3,none*2"
    holds U for 4 cycles, L for 2, D+L for 3, then nothing for 2 readings. Items are
    comma-separated ``BUTTON[+BUTTON][*N]`` (N >= 1, default 1) or ``none[*N]``.
    Raises InputError (one line) on bad text."""
    if not isinstance(text, str) or not text.strip():
        raise InputError("the key script is empty: give items like up*4,left*2,down+left*3,none*2")
    states: list[KeyState] = []
    for number, item in enumerate(text.split(","), start=1):
        where = f"key script item {number} ({item.strip()!r:.40})"
        match = _ITEM.fullmatch(item.lower())
        if match is None:
            raise InputError(f"{where} is not BUTTON[+BUTTON][*N], e.g. down+left*3")
        names = [n.strip() for n in match[1].split("+")]
        names = [] if names == ["none"] else names
        digits = (match[2] or "1").lstrip("0") or "0"
        if len(digits) > len(str(MAX_SCRIPT_CYCLES)):  # int() of 5,000 digits raises
            raise InputError(
                f"{where}: N has {len(digits)} digits; a script holds buttons for at most "
                f"{MAX_SCRIPT_CYCLES} cycles"
            )
        count = int(digits)
        bad = [n for n in names if n not in BUTTONS]
        if bad or len(set(names)) != len(names) or count < 1:
            why = f"unknown button {bad[0]!r}" if bad else "N < 1" if count < 1 else "twice"
            raise InputError(f"{where}: {why} (up, down, left, right, none; N >= 1)")
        try:
            state = _state(*names)
        except InputError as error:
            raise InputError(f"{where}: {error} (U, D, L, R, U+L, U+R, D+L, D+R)") from None
        if len(states) + count > MAX_SCRIPT_CYCLES:
            raise InputError(
                f"the key script holds buttons for more than {MAX_SCRIPT_CYCLES} cycles"
            )
        states += [state] * count
    return states


class KeySource:
    """Where the held buttons come from: opened (``with``) for the whole drive, ``poll``ed
    at every cycle boundary; ``poll`` never blocks and returns None to quit."""

    def __enter__(self) -> KeySource:
        return self

    def __exit__(self, *exc: object) -> None:
        """Nothing to undo (a terminal restores its mode here)."""

    def poll(self) -> KeyState | None:
        raise NotImplementedError


class ScriptedKeys(KeySource):
    """The states of ``parse_keys``, one per poll, then None (the end of the script)."""

    def __init__(self, states: Sequence[KeyState]) -> None:
        self.states, self.index = list(states), 0

    def poll(self) -> KeyState | None:
        self.index += 1
        return self.states[self.index - 1] if self.index <= len(self.states) else None


_KEYS: dict[bytes, KeyState | None] = {
    b"w": _state("up"), b"W": _state("up"), b"s": _state("down"), b"S": _state("down"),
    b"a": _state("left"), b"d": _state("right"),
    b"A": _state("down", "left"), b"D": _state("down", "right"),
    b" ": RELEASED, b"q": None, b"Q": None, b"\x04": None,
}  # fmt: skip
_ARROWS = {b"A": "up", b"B": "down", b"C": "right", b"D": "left"}
# cursor keys: ESC [ A, ESC O A (application mode), ESC [ 1 ; m A (modifier m, shift if
# m - 1 has bit 0), rxvt's shifted ESC [ a; a partial one at the end of a read waits
_ARROW = re.compile(rb"\x1b(?:\[(?:1;(\d+))?|O)([A-Da-d])")
_PARTIAL = re.compile(rb"\x1b(?:\[(?:1(?:;\d*)?)?|O)?\Z")


class TerminalKeys(KeySource):
    """A terminal's keys (module docstring), in cbreak mode while open: no echo, no line
    buffering, signals kept (Ctrl-C stops the drive as it stops ``play``). Its mode comes
    back on exit; keys typed before it opened are dropped."""

    def __init__(self, fd: int) -> None:
        self.fd, self.state, self.pending, self.quit = fd, RELEASED, b"", False
        self._saved: list | None = None

    def __enter__(self) -> TerminalKeys:
        import termios
        import tty

        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd, termios.TCSAFLUSH)
        return self

    def __exit__(self, *exc: object) -> None:
        import termios

        if self._saved is not None:
            with contextlib.suppress(termios.error, OSError):  # the terminal may be gone
                termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None

    def poll(self) -> KeyState | None:
        while not self.quit:
            try:
                if not select.select([self.fd], [], [], 0)[0]:
                    break
                data = os.read(self.fd, 256)
            except OSError:  # the terminal hung up
                data = b""
            self.quit = not data
            self.feed(data)
        return None if self.quit else self.state

    def feed(self, data: bytes) -> None:
        """Apply what the terminal sent: the last key wins, q anywhere quits."""
        buffer, at = self.pending + data, 0
        while at < len(buffer) and not self.quit:
            match = _ARROW.match(buffer, at)
            if match:
                name = _ARROWS[match[2].upper()]
                shift = match[2].islower() or (int(match[1] or 1) - 1) & 1
                sidestep = shift and name in ("left", "right")  # D+L / D+R, as on the RC-100
                self.state = _state("down", name) if sidestep else _state(name)
                at = match.end()
            elif buffer[at] == 0x1B and _PARTIAL.match(buffer, at):
                break  # the rest of an escape sequence is still to come
            else:
                key, at = buffer[at : at + 1], at + 1
                if key in _KEYS:
                    state = _KEYS[key]
                    self.quit = state is None
                    self.state = state or self.state
        self.pending = b"" if self.quit else buffer[at:]


def terminal_keys() -> KeySource:
    """The keys of the terminal on stdin (``TerminalKeys``); InputError (one line) when
    stdin is not a terminal."""
    try:
        fd = sys.stdin.fileno()
        is_tty = os.isatty(fd)
    except (AttributeError, ValueError, OSError):
        is_tty = False
    if not is_tty:
        raise InputError(
            "stdin is not a terminal: steer with the arrow keys in one, or give a key "
            "script with --keys (e.g. --keys up*4,left*2,none*2)"
        )
    return TerminalKeys(fd)


# ------------------------------------------------------------------ tables
@dataclass(frozen=True, eq=False)
class Table:
    """One piece in robot ticks: row j sent ``times_s[j]`` after the piece starts."""

    ticks: np.ndarray
    times_s: np.ndarray
    duration_s: float


@dataclass(frozen=True, eq=False)
class DriveTables:
    """Role -> piece -> Table, checked; ``plan``: all their rows (the ready pose first)
    at ``speed``, for the preflight and the ramp to the ready pose."""

    pieces: dict[str, dict[str, Table]]
    ready: np.ndarray
    speed: int
    plan: GaitPlan


def drive_tables(
    gaits: GaitSet, calibration: Calibration, speed: int | None = None, step_ms: float = 24.0
) -> DriveTables:
    """Sample every piece of every role at about ``step_ms`` and pass them through the
    safety gate; LimitError (naming role, piece, servo and time) or HardwareError (speed,
    step) before anything is sent."""
    calibration.check_robot(gaits.spec, "the steering set's robot")
    speed = calibration.speed_cap if speed is None else int(speed)
    check_speed(speed, calibration)
    low, high = STEP_MS_RANGE
    real = isinstance(step_ms, numbers.Real) and not isinstance(step_ms, bool)
    if not (real and math.isfinite(step_ms) and low <= step_ms <= high):
        raise HardwareError(f"`step_ms` must be a number of ms in {low:g}..{high:g}, got {step_ms}")
    ready = to_ticks(ready_pose(gaits.spec)[None, :], calibration)[0]
    pieces: dict[str, dict[str, Table]] = {}
    for role, cut in set_pieces(gaits, speed_cap_rad_s(speed)).items():
        pieces[role] = {}
        for name in PIECES:
            piece = cut.piece(name)
            times, targets = sample(piece, step_ms / 1000.0)
            try:
                ticks = to_ticks(targets, calibration, times)
            except LimitError as error:
                raise LimitError(f"{role} {name}: {error}") from None
            pieces[role][name] = Table(ticks, times, float(piece.duration_s))
    rows = np.vstack([ready[None, :]] + [t.ticks for p in pieces.values() for t in p.values()])
    step = max(1, round(step_ms))
    n = len(rows)
    delays, times = np.full(n, step, dtype=int), np.arange(n) * step / 1000.0
    plan = GaitPlan(rows, delays, times, speed, calibration, period_s=n * step / 1000.0)
    check_plan(plan)  # the whole table once more, with the speed
    return DriveTables(pieces=pieces, ready=ready, speed=speed, plan=plan)


def speed_warnings(tables: DriveTables) -> list[str]:
    """One line per role whose loop a servo at the drive's speed cannot follow."""
    lines, limit = [], f"but the drive runs at {tables.speed}"
    for role in ROLES:
        t = tables.pieces[role]["loop"]
        gaps = np.full(len(t.ticks), t.duration_s / len(t.ticks))
        text = keyframe_speed_shortfall(t.ticks, gaps, tables.speed, limit, tables.plan.robot)
        lines += [f"{role} loop: {text}"] if text else []
    return lines


# ------------------------------------------------------------------ driving
@dataclass
class DriveReport:
    """What drive_robot did: ``played`` lists (role, piece) in the order sent."""

    present: np.ndarray | None = None
    ramp_s: float = 0.0
    played: list[tuple[str, str]] = field(default_factory=list)
    steps_sent: int = 0
    max_late_ms: float = 0.0
    torque_off: bool = False

    def cycles(self) -> dict[str, int]:
        """Role -> gait cycles played (fade_in, loop and fade_out pieces)."""
        cycles = [role for role, piece in self.played if piece in PIECES[1:4]]
        return {role: cycles.count(role) for role in dict.fromkeys(cycles)}

    @property
    def summary(self) -> str:
        """One line for the user."""
        walked = ", ".join(f"{role} {n}" for role, n in self.cycles().items()) or "nothing"
        return (
            f"drove {walked} cycle(s); {self.steps_sent} steps, latest step "
            f"{self.max_late_ms:.1f} ms late; torque {'off' if self.torque_off else 'ON'}"
        )


class _StopError(Exception):
    """``stop`` was set: playing ends between two packets."""


class _Drive:
    """The playing loop of drive_robot: rows on time, every servo read back at least once
    in every HEALTH_INTERVAL_S (``health.HealthMonitor``: a read after each row, more in the
    waits between rows where they fit)."""

    def __init__(self, bus: Bus, tables: DriveTables, stop: threading.Event, report: DriveReport):
        self.bus, self.tables, self.stop, self.report = bus, tables, stop, report
        self.speeds = np.full(len(tables.ready), tables.speed, dtype=int)
        self.clock = time.monotonic()  # when the next piece is due
        self.health = HealthMonitor(bus)
        self.during = "the stand at the ready pose"
        """What is playing, for the health check's message."""

    def _sleep(self, until: float) -> None:
        while not self.stop.is_set() and (delay := until - time.monotonic()) > 0:
            time.sleep(min(delay, _POLL_S))

    def wait_until(self, due: float) -> None:
        """Until ``due``: the health reads that come due, sleeps between them, looking at
        ``stop`` (_StopError when it is set)."""
        self.health.wait_until(due, self.during, self.stop, self._sleep)
        if self.stop.is_set():
            raise _StopError

    def send(self, ticks: np.ndarray, due: float, time_s: float) -> None:
        self.wait_until(due)
        self.report.max_late_ms = max(self.report.max_late_ms, (time.monotonic() - due) * 1e3)
        calibration = self.tables.plan.calibration
        self.bus.sync_write(ticks, self.speeds, calibration=calibration, time_s=time_s)
        self.report.steps_sent += 1
        self.health.check(self.during)

    def piece(self, role: str, name: str) -> None:
        """Play one piece from when it is due, never earlier than now (a late start
        shifts the piece: no rows are sent in a burst)."""
        table = self.tables.pieces[role][name]
        start = max(self.clock, time.monotonic())
        self.during = f"{role} {name.replace('_', ' ')}"
        for row, t in zip(table.ticks, table.times_s, strict=True):
            self.send(row, start + float(t), float(t))
        self.clock = start + table.duration_s
        self.report.played.append((role, name))

    def rest(self, role: str) -> None:
        """The ready pose, where the exit ramp of ``role`` ends."""
        self.during = "the stand at the ready pose"
        self.send(self.tables.ready, max(self.clock, time.monotonic()), 0.0)
        self.report.played.append((role, REST))

    def idle(self) -> None:
        """Stand on the ready pose for IDLE_CYCLE_S (its health reads included)."""
        self.during = "the stand at the ready pose"
        self.clock = max(self.clock, time.monotonic()) + IDLE_CYCLE_S
        self.wait_until(self.clock)

    def run(self, keys: KeySource, log: Callable[[str], None]) -> None:
        """Read the keys at every cycle boundary and play, until quit or the end of the
        script (_StopError on ``stop``)."""
        walking: str | None = None
        while True:
            state = keys.poll()
            role = None if state is None else state.role
            if walking is not None and role == walking:
                self.piece(walking, "loop")
                continue
            if walking is not None:  # a change: finish this gait, back to ready
                self.piece(walking, "fade_out")
                self.piece(walking, "exit")
                if role is None:
                    self.rest(walking)
                    log("stopped at the ready pose" if state else "ending the drive")
                walking = None
            if state is None:
                return
            if role is None:
                self.idle()
                continue
            log(f"{role} ({state})")
            self.piece(role, "entry")
            self.piece(role, "fade_in")
            walking = role


def drive_robot(
    bus: Bus,
    gaits: GaitSet,
    calibration: Calibration,
    keys: KeySource | Sequence[KeyState],
    *,
    speed: int | None = None,
    step_ms: float = 24.0,
    stop: threading.Event | None = None,
    log_fn: Callable[[str], None] | None = None,
) -> DriveReport:
    """Steer the robot with a steering set, every safety rule of ``play`` kept.

    Args:
      bus: an open Bus of the set's robot.
      gaits: the steering set (``steer.load_set``).
      calibration: the robot's calibration (limits, speed cap, ramp speed).
      keys: a KeySource (``terminal_keys()``) or the states of ``parse_keys``.
      speed: moving speed of every row, 1..speed cap (None: the cap); the ramps of the
        pieces plan for it.
      step_ms: time between two rows in ms (a piece is cut into whole steps of about it).
      stop: set it (``StopOnSignal``) to stop at once: torque off, PlaybackInterruptedError.
      log_fn: receives one line per phase and per change of gait.

    Returns:
      A DriveReport, torque off. LimitError/HardwareError before any packet for tables
      that may not be sent; ServoError, ConnectionLostError, PlaybackInterruptedError
      after torque off (the message says whether it went off everywhere).
    """
    tables = drive_tables(gaits, calibration, speed, step_ms)  # nothing sent if it fails
    calibration.check_robot(bus.robot, f"the robot of the bus on {bus.port_name}")
    source = keys if isinstance(keys, KeySource) else ScriptedKeys(keys)
    stop = stop or threading.Event()
    log = log_fn or (lambda line: None)
    for line in speed_warnings(tables):
        log(f"warning: {line}")
    report = DriveReport()
    try:
        with source:
            report.present = preflight(bus, tables.plan, stop)
            log(f"all {bus.robot.num_servos} servos answer; moving slowly to the ready pose")
            _, report.ramp_s = ramp_to_start(bus, tables.plan, report.present, stop)
            drive = _Drive(bus, tables, stop, report)
            with contextlib.suppress(_StopError):
                drive.wait_until(time.monotonic() + SETTLE_S)
                log(
                    f"driving {gaits.name} at moving speed {tables.speed}: U forward, "
                    "D backward, L/R turn, D+L/D+R sidestep, release stops"
                )
                drive.clock = time.monotonic()
                drive.run(source, log)
                drive.wait_until(time.monotonic() + END_SETTLE_S)
        if stop.is_set():
            raise PlaybackInterruptedError("interrupted: drive stopped")
    except BaseException as error:
        if isinstance(error, KeyboardInterrupt):
            error = PlaybackInterruptedError("interrupted: drive stopped")
        if isinstance(error, EvogaitError):
            raise type(error)(str(error) + torque_off_note(bus)) from None
        torque_off_note(bus)
        raise
    failed = bus.torque_off()
    report.torque_off = not failed
    if failed:
        raise ServoError(
            f"drive done, but torque could not be switched off on servo(s) "
            f"{', '.join(map(str, failed))}: switch the robot's power off"
        )
    log("done; torque off on all servos")
    return report
