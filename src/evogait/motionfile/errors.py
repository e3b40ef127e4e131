"""The error of a RoboPlus Motion (.mtn) file that cannot be read or written."""

from __future__ import annotations

from evogait.errors import InputError
from evogait.transfer.errors import HardwareError


class MotionFileError(HardwareError, InputError):
    """A RoboPlus Motion (.mtn) file cannot be read or written."""
