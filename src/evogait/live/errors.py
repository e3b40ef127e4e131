"""Errors of the live robot: bus settings, the port, servos, a lost connection, a stop.

Each derives from ``HardwareError`` (``evogait.transfer.errors``): one line, exit status
2, or 130 for an interrupted playback.
"""

from __future__ import annotations

from evogait.errors import InputError, Interrupted
from evogait.transfer.errors import HardwareError


class BusSettingsError(HardwareError, InputError):
    """A bus setting (baud rate, USB latency timer) is not a finite number in its range."""


class PortError(HardwareError):
    """The serial port does not exist or cannot be opened."""


class ServoError(HardwareError):
    """Servos do not answer, or answer with an error status."""


class ConnectionLostError(HardwareError):
    """The bus connection dropped while the robot was moving."""


class PlaybackInterruptedError(HardwareError, Interrupted):
    """Playback was stopped by Ctrl-C (SIGINT) or SIGTERM; torque was switched off (exit 130)."""
