"""The bus to the robot's servos: a USB2Dynamixel / U2D2 with the official SDK.

Uses ``dynamixel_sdk`` (Robotis, Protocol 1.0): ping, read, write, and a group sync
write of goal position + moving speed (addresses 30..33) per step. A bus belongs to one
robot (its ``RobotSpec``: which IDs to ping, read and switch off, the joint names in
messages). Every sync write passes ``check_commands`` (``evogait.transfer.playback``).

Every wait is bounded: the baud rate and the latency timer are checked when the Bus is
made (a NaN latency would make every status-packet timeout NaN, i.e. never), a status
packet is awaited at most ``packet_timeout_ms`` (under 1 s), a whole exchange at most
twice that plus ``EXCHANGE_SLACK_MS`` (the SDK's own loops skip garbage and packets of
other IDs without looking at the clock; time this process was not running, up to
``MAX_STALL_CREDIT_MS``, does not count), and a write to the port at most
``WRITE_TIMEOUT_S``. Playback itself (preflight, ramp, health check, torque off) is
``evogait.live.play``.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import os
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from evogait.live.errors import BusSettingsError, ConnectionLostError, PortError, ServoError
from evogait.live.registers import (
    ADDR_CW_LIMIT,
    ADDR_CW_SLOPE,
    ADDR_GOAL_POSITION,
    ADDR_PRESENT_POSITION,
    ADDR_TORQUE_ENABLE,
    COMPLIANCE_SLOPES,
    PROTOCOL_VERSION,
    describe_error_bits,
)
from evogait.robot import default_robot
from evogait.robot.spec import RobotSpec
from evogait.transfer.calibration import Calibration, describe_servo
from evogait.transfer.errors import HardwareError
from evogait.transfer.playback import (
    check_commands,
)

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
