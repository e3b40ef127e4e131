"""Transfer to the physical Bioloid: calibration, CM-530 program, RoboPlus Motion, live bus.

- ``calibration``: simulated joint angles <-> robot ticks (sign/offset per ID), limits,
  speed cap, calibration file.
- ``plan``: a gait sampled into robot ticks per step (shared by the two paths below).
- ``cm530``: C program + Makefile + README for the CM-530 (Robotis Embedded C API).
- ``mtn``: RoboPlus Motion (.mtn) export and import.
- ``bus``: live playback and pose reading over a USB2Dynamixel/U2D2 (``dynamixel-sdk``).
- ``recorder``: ``evogait record``: playback plus reads between goal rows; the step test.
- ``recording``: the recording file format.
- ``stop``: Ctrl-C and SIGTERM as a stop request for playback.
"""

from __future__ import annotations

from evogait.hardware.calibration import Calibration, load_calibration, save_calibration
from evogait.hardware.errors import HardwareError
from evogait.hardware.plan import GaitPlan, make_plan

__all__ = [
    "Calibration",
    "GaitPlan",
    "HardwareError",
    "load_calibration",
    "make_plan",
    "save_calibration",
]
