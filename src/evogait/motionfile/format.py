"""The RoboPlus Motion (.mtn, version 1.01) format: its constants, pages and slots.

Format (fact sheet section 7): UTF-8 with a BOM, header ``type=motion``,
``version=1.01``, ``enable=`` and ``motor_type=`` with 26 values (IDs 0..25), then
pages between ``page_begin`` and ``page_end`` (name, compliance, play_param, step
lines of 26 goal positions + pause + play time, times in multiples of 8 ms), and ``=#``
at the end. Pages are numbered 1.. in file order. A page holds at most 7 steps.

The bounds below (``MAX_STEP_S`` etc.) are what a readable (and writable) motion may
ask for; ``evogait.motionfile.read`` checks them, ``write`` stays within them.
"""

import re
from dataclasses import dataclass

import numpy as np

from evogait.motionfile.errors import MotionFileError
from evogait.robot.spec import RobotSpec
from evogait.transfer.playback import (
    MAX_PERIOD_S,
)

BOM = "\ufeff"
NUM_SLOTS = 26  # IDs 0..25; slot 0 is a dummy
STEPS_PER_PAGE = 7
MAX_PAGES = 255
TICK_S = 0.008  # the Robotis motion engine's tick
DEFAULT_COMPLIANCE = 5  # slope 2**5 = 32, the AX-12 default
COMPLIANCE_LEVELS = range(1, 8)  # slopes 2..128, the AX-12's seven steps
DEFAULT_INERTIAL_FORCE = 5  # what the Robotis walking pages use
INTERPOLATIONS = ("linear", "smooth")
DEFAULT_EXPORT_STEPS = 32
VERSIONS = ("1.00", "1.01")  # older stock files say 1.00, same layout
# Bounds of a readable (and writable) motion. The fact sheet gives the page and step
# counts; the others are evogait's: far beyond the Robotis motions (steps of 0.08 s,
# speed rates 2.1-2.7, repeat 1) yet finite, so no file can ask for an endless motion.
MAX_STEP_S = 60.0  # play or pause time of one step, as written
SPEED_RATE_MIN, SPEED_RATE_MAX = 0.01, 100.0
MAX_REPEAT = 255  # a byte in the Robotis page header
MAX_LOOP_S = MAX_PERIOD_S  # the played pages, repeats included (5 minutes)
MAX_KEYFRAMES = 10_000  # keyframes of the played pages, repeats included
MAX_TIMESTAMPS = 40_000  # of the imported gait (5 minutes at 8 ms is 37,500)
MAX_FILE_BYTES = 4 * 1024 * 1024  # 255 full pages take about 300 kB
SLOT_MAX = 4095  # slots of no servo of the robot (MX servos reach 4095); the robot's own
# slots: its tick limits (AX-12: 0..1023)
# Lines end in LF, CRLF or CR alike (RoboPlus writes CRLF, other tools LF, old Mac ones
# CR): ``re.MULTILINE``'s ^ and $ know only LF, so these spell the line ends out.
LINE_END = re.compile(r"\r\n|\r|\n")
"""The three line ends, in the order a splitter must try them."""


@dataclass(frozen=True)
class MotionPage:
    """One RoboPlus Motion page.

    Attributes:
      name: page name (may be empty).
      compliance: 26 compliance levels (IDs 0..25).
      next_page, exit_page, repeat: play_param links and repeat count.
      speed_rate: playback speed multiplier (> 0).
      inertial_force: "ctrl inertial force" (kept, not interpreted).
      poses: (num_steps, 26) goal positions.
      pauses_s: (num_steps,) pause after each step in s, as written.
      times_s: (num_steps,) play (move) time of each step in s, as written.
    """

    name: str
    compliance: tuple[int, ...]
    next_page: int
    exit_page: int
    repeat: int
    speed_rate: float
    inertial_force: int
    poses: np.ndarray
    pauses_s: np.ndarray
    times_s: np.ndarray


@dataclass(frozen=True)
class MotionFile:
    """A parsed .mtn file: header flags and its pages (page k is ``pages[k - 1]``)."""

    enable: tuple[int, ...]
    motor_type: tuple[int, ...]
    pages: tuple[MotionPage, ...]


def slot_ids(robot: RobotSpec) -> np.ndarray:
    """The slot (= bus ID) of each of the robot's servos, in its servo order."""
    ids = np.asarray(robot.servo_ids)
    if ids.max() >= NUM_SLOTS:
        raise MotionFileError(
            f"robot {robot.name} has servo IDs above {NUM_SLOTS - 1}, which a motion file "
            "cannot hold"
        )
    return ids


def slot_bounds(robot: RobotSpec) -> list[tuple[int, int]]:
    """(lo, hi) goal position of each slot: the robot's tick limits, else 0..SLOT_MAX."""
    bounds = [(0, SLOT_MAX)] * NUM_SLOTS
    for slot, limits in zip(slot_ids(robot), robot.tick_limits, strict=True):
        bounds[slot] = limits
    return bounds


def enable_flags(robot: RobotSpec) -> list[str]:
    """The 26 ``enable`` flags: "1" for the robot's servo IDs, "0" for the other slots."""
    flags = ["0"] * NUM_SLOTS
    for slot in slot_ids(robot):
        flags[slot] = "1"
    return flags
