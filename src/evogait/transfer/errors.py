"""Errors of the hardware transfer.

Every error derives from ``evogait.errors``: the evogait CLI prints it as one line on
stderr and exits with status 2 (130 for an interrupted playback), never with a traceback.
The checked atomic writers (``write_text_atomic``, ``write_tree_atomic``) live in
``evogait.atomic``, re-exported here.
"""

from __future__ import annotations

from evogait.atomic import (  # noqa: F401 - re-exported
    WriteError,
    check_tree,
    write_text_atomic,
    write_tree_atomic,
)
from evogait.errors import EvogaitError, InputError, Interrupted
from evogait.outputs import OutputExistsError, check_output  # noqa: F401 - re-exported


class HardwareError(EvogaitError):
    """Base of every hardware-transfer error; one line, exit status 2."""


class CalibrationError(HardwareError, InputError):
    """The calibration file is missing, malformed or inconsistent."""


class LimitError(HardwareError, InputError):
    """A gait (or pose) leaves the per-joint limits of the calibration."""


class MotionFileError(HardwareError, InputError):
    """A RoboPlus Motion (.mtn) file cannot be read or written."""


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
