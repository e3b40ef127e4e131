"""The health check of a playing robot: every servo read back within HEALTH_INTERVAL_S.

While a gait plays (``play``, ``record``, ``drive``), every servo of the robot is read
back at least once in every ``HEALTH_INTERVAL_S`` (0.5 s; ``HealthMonitor``): it must
answer, without error bits (overload, overheating, input voltage, ...); an alarm on any
servo ends the run.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable

from evogait.live.bus import Bus
from evogait.live.errors import ConnectionLostError, ServoError
from evogait.live.registers import ADDR_PRESENT_POSITION, describe_error_bits


def check_status(bus: Bus, servo_id: int, error: int, when: str) -> None:
    """ServoError naming the servo and its error bits unless ``error`` (a status packet's
    error byte) is 0 (``when``: 'while moving to the first pose', for the message)."""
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
    check_status(bus, servo_id, error, f"during {during}")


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
