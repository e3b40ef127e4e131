"""Live playback and pose reading over a USB2Dynamixel / U2D2 with the official SDK.

Uses ``dynamixel_sdk`` (Robotis, Protocol 1.0): ping, read, write, and a group sync
write of goal position + moving speed (addresses 30..33) per step. A bus belongs to one
robot (its ``RobotSpec``: which IDs to ping, read and switch off, the joint names in
messages); playback takes the plan's robot, which must be the bus'. Safety rules:

- every servo of the robot (Type A: all 18) must answer a ping first (the missing ones
  are named);
- every servo's own angle-limit registers (6/8) must admit the whole gait;
- the robot moves from its present pose to the gait's first pose slowly (ramp speed),
  every servo arriving together, and must get there;
- goals never leave the calibration's limits, speeds never exceed the speed cap and
  are never 0 (0 would mean full speed): the whole plan passes ``check_plan`` before
  the first packet, and every sync write passes ``check_commands`` again;
- a Ctrl-C during the preflight stops before the first motion command;
- while a gait plays, every servo of the robot is read back at least once in every
  ``HEALTH_INTERVAL_S`` (0.5 s; ``HealthMonitor``): it must answer, without error bits
  (overload, overheating, input voltage, ...); an alarm on any servo ends playback;
- torque goes off on all servos (0 to address 24) on Ctrl-C, on any error and at the
  end, unless asked to hold;
- every wait is bounded: the baud rate and the latency timer are checked when the Bus is
  made (a NaN latency would make every status-packet timeout NaN, i.e. never), a status
  packet is awaited at most ``packet_timeout_ms`` (under 1 s), a whole exchange at most
  twice that plus ``EXCHANGE_SLACK_MS`` (the SDK's own loops skip garbage and packets of
  other IDs without looking at the clock; time this process was not running, up to
  ``MAX_STALL_CREDIT_MS``, does not count), a write to the port at most ``WRITE_TIMEOUT_S``,
  and the ramp at most 1.5 x its travel time + 2 s; a servo that stops answering ends
  playback with one line of error, torque switched off.

Recording (``evogait record``) is playback with a ``PlaybackObserver``: it is told of
every gait row sent and is handed the waits between rows, in which it may read servos;
it never sends motion commands and must return by the time the next row is due.
"""

from __future__ import annotations

import collections
import contextlib
import math
import numbers
import os
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from evogait.robot import default_robot
from evogait.robot.spec import RobotSpec
from evogait.transfer.calibration import Calibration, describe_servo
from evogait.transfer.errors import (
    BusSettingsError,
    ConnectionLostError,
    HardwareError,
    PlaybackInterruptedError,
    PortError,
    ServoError,
)
from evogait.transfer.playback import (
    GaitPlan,
    check_commands,
    check_plan,
    ramp_duration_ms,
    ramp_speeds,
)

ADDR_CW_LIMIT = 6
ADDR_TORQUE_ENABLE = 24
ADDR_CW_SLOPE = 28
ADDR_GOAL_POSITION = 30
ADDR_PRESENT_POSITION = 36
PROTOCOL_VERSION = 1.0
DEFAULT_BAUD = 1_000_000
DEFAULT_LATENCY_MS = 16  # USB latency timer of FTDI-based adapters (USB2Dynamixel, U2D2)
LATENCY_RANGE_MS = (1.0, 255.0)
"""The FTDI latency timer's range."""
BAUD_RATES = (
    9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
    1_000_000, 1_152_000, 2_000_000, 2_500_000, 3_000_000, 3_500_000, 4_000_000,
)  # fmt: skip
"""The baud rates the SDK's port opens at."""
MAX_STATUS_BYTES = 255 + 4
"""The longest Protocol 1.0 status packet: LEN is one byte, plus header, ID and LEN."""
EXCHANGE_SLACK_MS = 20.0
"""Added to twice the packet timeout: the most one request/response exchange may take."""
HOST_STALL_MS = 50.0
"""A gap this long between two reads of the port within one exchange is time this process
did not run (a loaded machine): the SDK's receive loop reads without pausing. Such gaps
are not counted against the exchange bound (the answer may be waiting in the port)."""
MAX_STALL_CREDIT_MS = 2000.0
"""The most such gaps may extend one exchange, so the bound stays a bound."""
WRITE_TIMEOUT_S = 1.0
"""The most a write to the port may block (the adapter or the pty stops taking bytes)."""
RAMP_TOLERANCE_TICKS = 20  # how close the ramp must get (gravity load leaves an error)
RAMP_POLL_S = 0.1
COMPLIANCE_SLOPES = (2, 4, 8, 16, 32, 64, 128)
"""The 7 compliance slopes an AX-12 tells apart (addresses 28/29); 32 is the default."""
ERROR_BITS = {
    0: "input voltage error (battery low or supply out of range)",
    1: "angle limit error (goal outside its CW/CCW limit registers 6/8)",
    2: "overheating error",
    3: "range error",
    4: "checksum error",
    5: "overload error",
    6: "instruction error",
}


try:
    import termios

    _PORT_ERRORS: tuple[type[BaseException], ...] = (OSError, termios.error)
except ImportError:  # pragma: no cover - Windows
    _PORT_ERRORS = (OSError,)
_GLITCH3 = (0, -1, 0)


def _sdk() -> Any:
    try:
        import dynamixel_sdk  # type: ignore[import-untyped]
    except ImportError:  # pragma: no cover - depends on the environment
        raise HardwareError(
            "live playback needs the Robotis SDK: pip install 'dynamixel-sdk>=4.0,<5'"
        ) from None
    return dynamixel_sdk


def check_bus_settings(baud: object, latency_ms: object) -> tuple[int, float]:
    """(baud, latency_ms) as int and float; BusSettingsError (one line) unless ``baud`` is
    one of BAUD_RATES and ``latency_ms`` a finite number in LATENCY_RANGE_MS."""
    if isinstance(baud, bool) or not isinstance(baud, numbers.Real):
        raise BusSettingsError(f"baud must be a whole number, got {baud!r:.40}")
    if not math.isfinite(float(baud)) or float(baud) not in BAUD_RATES:
        raise BusSettingsError(
            f"baud {baud!r:.40} is not one the SDK opens a port at "
            f"({', '.join(map(str, BAUD_RATES))})"
        )
    low, high = LATENCY_RANGE_MS
    if isinstance(latency_ms, bool) or not isinstance(latency_ms, numbers.Real):
        raise BusSettingsError(f"latency_ms must be a number of ms, got {latency_ms!r:.40}")
    latency = float(latency_ms)
    if not (math.isfinite(latency) and low <= latency <= high):
        raise BusSettingsError(
            f"latency_ms must be a finite number in {low:g}..{high:g} (the USB latency "
            f"timer), got {latency_ms!r:.40}"
        )
    return int(baud), latency


def packet_timeout_ms(baud: int, latency_ms: float, packet_length: int) -> float:
    """How long a status packet of ``packet_length`` bytes is awaited: its transfer time
    (10 bits a byte) + 2 x latency + 2 ms; finite and under 1 s for checked settings."""
    length = min(max(int(packet_length), 0), MAX_STATUS_BYTES)
    return 10_000.0 / baud * length + 2.0 * latency_ms + 2.0


class _ExchangeTimeoutError(Exception):
    """An exchange ran past its bound (raised inside the SDK's receive loop)."""


def describe_error_bits(error: int) -> str:
    """'overload error, angle limit error' for a status packet's error byte."""
    return ", ".join(text for bit, text in ERROR_BITS.items() if error & (1 << bit))


class Bus:
    """One serial port with a robot's AX-12 servos on it (Protocol 1.0).

    Every call turns SDK and serial failures into HardwareError subclasses with one
    line of text. Use as a context manager; the port closes on exit. Calls that take
    ``ids`` default to all of the robot's servos.
    """

    def __init__(
        self,
        port: str,
        baud: int = DEFAULT_BAUD,
        latency_ms: float = DEFAULT_LATENCY_MS,
        robot: RobotSpec | None = None,
    ) -> None:
        self.baud, self.latency_ms = check_bus_settings(baud, latency_ms)  # before anything
        self.robot = robot or default_robot()
        self.port_name = port
        self._sdk = _sdk()
        self._port: Any = None
        self._packet: Any = None
        self.lost = False

    # ------------------------------------------------------------ open/close
    def open(self) -> Bus:
        """Open the port; PortError with the reason if that fails."""
        if os.sep in self.port_name and not os.path.exists(self.port_name):
            raise PortError(
                f"port {self.port_name} does not exist (is the USB2Dynamixel/U2D2 plugged in? "
                "see ls /dev/ttyUSB* /dev/ttyACM*)"
            )
        baud, latency_ms = self.baud, self.latency_ms

        class PortHandler(self._sdk.PortHandler):  # type: ignore[name-defined,misc]
            """The SDK's port, bounded: a status packet is awaited ``packet_timeout_ms``
            (this bus' latency; the SDK fixes it at 16 ms), a whole exchange at most twice
            that + EXCHANGE_SLACK_MS, on the monotonic clock (the SDK's is time.time())."""

            exchange_end_ms: float | None = None
            last_read_ms = 0.0
            stall_credit_ms = 0.0

            def getCurrentTime(self) -> float:  # noqa: N802
                return time.monotonic() * 1000.0

            def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802
                self.setPacketTimeoutMillis(packet_timeout_ms(baud, latency_ms, packet_length))

            def setPacketTimeoutMillis(self, msec: float) -> None:  # noqa: N802
                bound = packet_timeout_ms(baud, latency_ms, MAX_STATUS_BYTES)
                msec = float(msec)
                msec = min(msec, bound) if math.isfinite(msec) and msec > 0 else bound
                self.packet_start_time = self.getCurrentTime()
                self.packet_timeout = msec
                self.exchange_end_ms = self.packet_start_time + 2.0 * msec + EXCHANGE_SLACK_MS
                self.last_read_ms = self.packet_start_time
                self.stall_credit_ms = 0.0

            def readPort(self, length: int) -> Any:  # noqa: N802
                end = self.exchange_end_ms
                if end is not None:
                    now = self.getCurrentTime()
                    gap = now - self.last_read_ms
                    if gap > HOST_STALL_MS and self.stall_credit_ms < MAX_STALL_CREDIT_MS:
                        # this process was not running: the bus' time did not run out,
                        # and its answer may be waiting; both clocks move on by the gap
                        gap = min(gap, MAX_STALL_CREDIT_MS - self.stall_credit_ms)
                        self.stall_credit_ms += gap
                        self.packet_start_time += gap
                        end = self.exchange_end_ms = end + gap
                    self.last_read_ms = now
                    if now > end:
                        self.exchange_end_ms = None
                        raise _ExchangeTimeoutError
                return super().readPort(length)

        self._port = PortHandler(self.port_name)
        self._packet = self._sdk.PacketHandler(PROTOCOL_VERSION)
        try:
            self._port.baudrate = self.baud
            opened = self._port.openPort()
        except Exception as error:  # serial.SerialException, OSError, ValueError
            raise PortError(f"cannot open port {self.port_name}: {_reason(error)}") from None
        if not opened:
            raise PortError(
                f"cannot open port {self.port_name} at {self.baud} bps (unsupported baud rate?)"
            )
        try:
            self._port.ser.write_timeout = WRITE_TIMEOUT_S
        except Exception as error:  # serial.SerialException
            self.close()
            raise PortError(f"cannot set up port {self.port_name}: {_reason(error)}") from None
        return self

    def close(self) -> None:
        """Close the port (errors while closing are ignored)."""
        if self._port is not None and self._port.is_open:
            with contextlib.suppress(Exception):  # the port may already be gone
                self._port.closePort()

    def __enter__(self) -> Bus:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------ primitives
    def _call(self, what: str, fn: Callable[..., Any], *args: Any, glitch: Any = None) -> Any:
        """Run one SDK call; port failures become ConnectionLostError.

        The SDK can trip over a late or short status packet (an IndexError inside
        ``ping``, say); that counts as a failed exchange and returns ``glitch``.
        """
        if self.lost:
            raise ConnectionLostError(f"connection to {self.port_name} is lost")
        # A Ctrl-C inside an earlier call can leave the SDK's busy flag set.
        self._port.is_using = False
        try:
            return fn(self._port, *args)
        except _PORT_ERRORS as error:  # serial.SerialException is an OSError
            self.lost = True
            raise ConnectionLostError(
                f"connection to {self.port_name} lost during {what}: {_reason(error)}"
            ) from None
        except (IndexError, ValueError, TypeError, _ExchangeTimeoutError):
            self._port.is_using = False
            return glitch

    def ping(self, servo_id: int) -> bool:
        """True if the servo answers a ping (one retry)."""
        for _ in range(2):
            _, result, _ = self._call("ping", self._packet.ping, servo_id, glitch=_GLITCH3)
            if result == self._sdk.COMM_SUCCESS:
                return True
        return False

    def missing(self, ids: Iterable[int] | None = None) -> list[int]:
        """IDs that do not answer a ping."""
        return [servo_id for servo_id in self._ids(ids) if not self.ping(servo_id)]

    def _ids(self, ids: Iterable[int] | None) -> tuple[int, ...]:
        return self.robot.servo_ids if ids is None else tuple(ids)

    def describe(self, servo_id: int) -> str:
        """'servo 13 (r_knee)', the joint name from the bus' robot."""
        return describe_servo(servo_id, self.robot)

    def read(
        self, servo_id: int, address: int, length: int, retries: int = 1
    ) -> tuple[list[int], int]:
        """Read ``length`` bytes; (data, error byte). ServoError if it never answers."""
        for _ in range(retries + 1):
            data, result, error = self._call(
                "a read", self._packet.readTxRx, servo_id, address, length, glitch=([], -1, 0)
            )
            if result == self._sdk.COMM_SUCCESS and len(data) == length:
                return list(data), int(error)
        raise ServoError(
            f"{self.describe(servo_id)} does not answer on {self.port_name} "
            f"(read of address {address}: {self._packet.getTxRxResult(result)})"
        )

    def read_word(self, servo_id: int, address: int) -> tuple[int, int]:
        """(value, error byte) of a 2-byte register."""
        data, error = self.read(servo_id, address, 2)
        return data[0] | (data[1] << 8), error

    def read_positions(self, ids: Sequence[int] | None = None) -> np.ndarray:
        """Present positions (address 36) of ``ids``; ServoError naming the silent ones."""
        values, silent = [], []
        for servo_id in self._ids(ids):
            try:
                values.append(self.read_word(servo_id, ADDR_PRESENT_POSITION)[0])
            except ServoError:
                silent.append(servo_id)
                values.append(-1)
        if silent:
            raise ServoError(
                f"servo(s) {', '.join(map(str, silent))} do not answer on {self.port_name}"
            )
        return np.asarray(values, dtype=int)

    def read_angle_limits(self, ids: Sequence[int] | None = None) -> np.ndarray:
        """(len(ids), 2) CW/CCW angle-limit registers (addresses 6..9)."""
        limits = []
        for servo_id in self._ids(ids):
            data, _ = self.read(servo_id, ADDR_CW_LIMIT, 4)
            limits.append((data[0] | data[1] << 8, data[2] | data[3] << 8))
        return np.asarray(limits, dtype=int)

    def sync_write(
        self,
        goals: np.ndarray,
        speeds: np.ndarray,
        ids: Sequence[int] | None = None,
        calibration: Calibration | None = None,
        time_s: float | None = None,
    ) -> None:
        """One SYNC WRITE (instruction 0x83) of goal position + moving speed to ``ids``.

        The command passes ``check_commands`` first (the last line of defence): a
        non-finite, fractional or out-of-limit goal or a speed outside 1..speed cap
        raises LimitError and nothing is sent.

        Args:
          goals: (len(ids),) ticks inside the limits.
          speeds: (len(ids),) moving speeds, 1..speed cap (never 0).
          ids: servo IDs, in the order of goals and speeds; None = the robot's.
          calibration: limits and speed cap (of the bus' robot); None = the AX-12's
            range 0..1023.
          time_s: time of this command within the gait cycle, for messages.
        """
        ids = self._ids(ids)
        goal_ticks, _ = check_commands(
            goals,
            speeds,
            calibration,
            None if time_s is None else [time_s],
            ids=ids,
            robot=self.robot,
        )
        speed_units = np.broadcast_to(np.asarray(speeds), goal_ticks.shape).astype(int)
        group = self._sdk.GroupSyncWrite(self._port, self._packet, ADDR_GOAL_POSITION, 4)
        for servo_id, goal, speed in zip(ids, goal_ticks, speed_units, strict=True):
            goal, speed = int(goal), int(speed)
            group.addParam(servo_id, [goal & 0xFF, goal >> 8, speed & 0xFF, speed >> 8])
        result = self._call("a sync write", lambda port: group.txPacket(), glitch=-1)
        if result != self._sdk.COMM_SUCCESS:
            self.lost = True
            raise ConnectionLostError(
                f"sync write failed on {self.port_name}: {self._packet.getTxRxResult(result)}"
            )

    def write(self, servo_id: int, address: int, data: Sequence[int]) -> None:
        """WRITE (instruction 0x03) of ``data`` bytes from ``address``; ServoError if it
        is not acknowledged or the status packet has error bits. Not for motion
        registers (30..35): goals go through ``sync_write`` and its checks only."""
        if address <= 35 and address + len(data) > 30:
            raise HardwareError(f"goal/speed registers are written by sync_write only ({address})")
        result, error = self._call(
            "a write", self._packet.writeTxRx, servo_id, address, len(data), list(data),
            glitch=(-1, 0),
        )  # fmt: skip
        if result != self._sdk.COMM_SUCCESS:
            raise ServoError(
                f"{self.describe(servo_id)} does not answer on {self.port_name} "
                f"(write of address {address}: {self._packet.getTxRxResult(result)})"
            )
        if error:
            raise ServoError(
                f"{self.describe(servo_id)} reports {describe_error_bits(error)} "
                f"(write of address {address})"
            )

    def write_compliance_slope(self, servo_id: int, slope: int) -> None:
        """Write one of the AX-12's slopes (2, 4, ..., 128) to CW/CCW slope (28/29)."""
        if slope not in COMPLIANCE_SLOPES:
            raise HardwareError(
                f"compliance slope {slope} is not one of {', '.join(map(str, COMPLIANCE_SLOPES))}"
            )
        self.write(servo_id, ADDR_CW_SLOPE, [slope, slope])

    def torque_off(self, ids: Sequence[int] | None = None) -> list[int]:
        """Write 0 to Torque Enable (24) of every servo; returns the IDs that failed."""
        failed = []
        for servo_id in self._ids(ids):
            ok = False
            for _ in range(2):
                try:
                    result, _ = self._call(
                        "torque off",
                        self._packet.write1ByteTxRx,
                        servo_id,
                        ADDR_TORQUE_ENABLE,
                        0,
                        glitch=(-1, 0),
                    )
                except ConnectionLostError:
                    break
                if result == self._sdk.COMM_SUCCESS:
                    ok = True
                    break
            if not ok:
                failed.append(servo_id)
        return failed


def _reason(error: BaseException) -> str:
    args: tuple[Any, ...] = tuple(getattr(error, "args", ()))
    if len(args) == 2 and isinstance(args[0], int) and isinstance(args[1], str):
        return f"[Errno {args[0]}] {args[1]}"  # termios.error, OSError
    text = str(error).strip() or type(error).__name__
    return text.splitlines()[0]


# ------------------------------------------------------------------ playback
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


def read_pose(bus: Bus) -> tuple[np.ndarray, list[int]]:
    """Present positions of every servo of the bus' robot, in its servo order, -1 for the
    silent ones; (ticks, silent IDs)."""
    ticks, silent = [], []
    for servo_id in bus.robot.servo_ids:
        try:
            ticks.append(bus.read_word(servo_id, ADDR_PRESENT_POSITION)[0])
        except ServoError:
            ticks.append(-1)
            silent.append(servo_id)
    return np.asarray(ticks, dtype=int), silent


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


def _check_status(bus: Bus, servo_id: int, error: int, when: str) -> None:
    if error:
        raise ServoError(f"{bus.describe(servo_id)} reports {describe_error_bits(error)} {when}")


def health_check(bus: Bus, servo_id: int, during: str) -> None:
    """Read one servo's present position: ConnectionLostError if it does not answer,
    ServoError if it reports error bits (``during``: 'cycle 3', for the message)."""
    try:
        _, error = bus.read_word(servo_id, ADDR_PRESENT_POSITION)
    except ServoError:
        raise ConnectionLostError(
            f"{bus.describe(servo_id)} stopped answering during {during} (power or cable lost?)"
        ) from None
    _check_status(bus, servo_id, error, f"during {during}")


HEALTH_INTERVAL_S = 0.5
"""While a gait plays (``play``, ``record``, ``drive``), every servo of the robot is read
back at least once in every interval of this length; an alarm on any one ends the run."""
HEALTH_SLACK_S = 0.1
"""The part of the interval a planned read may come late (a row sent first, a sleep that
overran): the reads are planned ``HEALTH_INTERVAL_S - HEALTH_SLACK_S`` apart per servo."""
_FIRST_READ_COST_S = 0.002  # a read's assumed duration until one has been timed


class HealthMonitor:
    """The health check of a playing robot: its servos read one at a time, round-robin,
    evenly spread in time, so that each is read at least once in every HEALTH_INTERVAL_S.

    Read k (of servo ``ids[k % n]``, n servos) is due at ``start + k * slot_s`` with
    ``slot_s = (HEALTH_INTERVAL_S - HEALTH_SLACK_S) / n``: 22 ms for the Type A's 18, so
    each servo is due every 0.4 s and may be read up to HEALTH_SLACK_S late. A read is one
    READ of present position (2 bytes); its status packet carries the servo's error bits.

    Bus time: at 1 Mbps a read is ~0.2 ms of bytes, but on a USB2Dynamixel/U2D2 an exchange
    waits for the adapter's USB latency timer: about 1-2 ms per read at ``--latency-ms 1``
    (18 reads per 0.4 s: 45 reads/s, some 5-10 % of the bus), about 17 ms at the FTDI
    default of 16 ms (some 75 %: one read still fits in each gap of 24 ms rows, but little
    else; set the latency timer to 1 ms). ``check`` with a deadline starts a read only
    if, at the slowest of the last 8 reads, it ends before that deadline (the next row).
    A bus slower than the plan (reads longer than ``slot_s``) or a stall of this process
    delays the sweep, never bunches the reads: a full sweep then takes n reads' time.
    """

    def __init__(self, bus: Bus, interval_s: float = HEALTH_INTERVAL_S) -> None:
        self.bus = bus
        self.ids = bus.robot.servo_ids
        self.slot_s = (interval_s - HEALTH_SLACK_S) / len(self.ids)
        self.start = time.monotonic()
        self.done = 0
        """Reads done so far (the next is of ``ids[done % n]``)."""
        self._costs: collections.deque[float] = collections.deque(maxlen=8)

    def next_due(self) -> float:
        """When the next read is due (monotonic s)."""
        return self.start + self.done * self.slot_s

    def _fits(self, deadline: float) -> bool:
        cost = max(self._costs) if self._costs else _FIRST_READ_COST_S
        return time.monotonic() + 1.5 * cost + 0.001 <= deadline

    def check(self, during: str, deadline: float | None = None) -> int:
        """Do the reads whose time has come.

        Args:
          during: what is playing, for the message ('cycle 3').
          deadline: only start reads that end before it (monotonic s: the next row); None:
            every read that is due (just after a row was sent).

        Returns:
          The number of servos read. Raises ConnectionLostError for a servo that does
          not answer, ServoError for one that reports error bits.
        """
        late = time.monotonic() - self.next_due()
        if late > HEALTH_SLACK_S:  # this process stalled: go on from here, in no burst
            self.start += late
        num_read = 0
        while num_read < len(self.ids) and self.next_due() <= time.monotonic():
            if deadline is not None and not self._fits(deadline):
                break
            before = time.monotonic()
            health_check(self.bus, self.ids[self.done % len(self.ids)], during)
            self._costs.append(time.monotonic() - before)
            self.done += 1
            num_read += 1
        return num_read

    def wait_until(
        self, due: float, during: str, stop: threading.Event, wait: Callable[[float], None]
    ) -> None:
        """Until ``due`` (or ``stop``): the reads that come due, and ``wait(until)`` between
        them (``wait`` must return by ``until``)."""
        while not stop.is_set() and time.monotonic() < due:
            self.check(during, deadline=due)
            pending = self.next_due() <= time.monotonic()  # a read that does not fit
            wait(due if pending else min(due, self.next_due()))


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
            _check_status(bus, servo_id, error, "while moving to the first pose")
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
            raise type(error)(str(error) + _torque_off_note(bus)) from None
        _torque_off_note(bus)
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


def _torque_off_note(bus: Bus) -> str:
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
