"""Errors shared by every path to the physical robot: the base, calibration and limits.

Every error derives from ``evogait.errors``: the evogait CLI prints it as one line on
stderr and exits with status 2 (130 for an interrupted playback), never with a traceback.
The errors of the bus are ``evogait.live.errors``, that of the motion file
``evogait.motionfile.errors``; the checked atomic writers are ``evogait.atomic``, the
output-path rule ``evogait.outputs``.
"""

from __future__ import annotations

from evogait.errors import EvogaitError, InputError


class HardwareError(EvogaitError):
    """Base of every hardware-transfer error; one line, exit status 2."""


class CalibrationError(HardwareError, InputError):
    """The calibration file is missing, malformed or inconsistent."""


class LimitError(HardwareError, InputError):
    """A gait (or pose) leaves the per-joint limits of the calibration."""
