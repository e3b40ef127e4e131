"""RoboPlus Motion (.mtn, version 1.01) export and import.

Format (fact sheet section 7): UTF-8 with a BOM, header ``type=motion``,
``version=1.01``, ``enable=`` and ``motor_type=`` with 26 values (IDs 0..25), then
pages between ``page_begin`` and ``page_end`` (name, compliance, play_param, step
lines of 26 goal positions + pause + play time, times in multiples of 8 ms), and ``=#``
at the end. Pages are numbered 1.. in file order. A page holds at most 7 steps.

Reading accepts what real RoboPlus installs write: version 1.00 or 1.01, with or
without a BOM, with or without ``=#``; anything after the last ``page_end`` (blanks,
stray bytes) is ignored, unless it starts another page (a truncated file). What
protects the robot stays strict: goal positions within the tick limits (0..1023) for
the robot's servo IDs (Type A: 1..18; the 26 slots stay RoboPlus' IDs 0..25), at most 7
steps per page and 255 pages, page links to pages of the file, and bounds on times,
speed rates and repeat counts (``MAX_STEP_S`` etc. below) so that no file can ask for
a motion longer than ``MAX_LOOP_S`` or for more than ``MAX_KEYFRAMES`` keyframes; all
checked before any array is built.

Played motion (import): pages A..B in file order, each page ``repeat count`` times
(its ``play_param`` next/exit links are not followed: the range is the loop). Each step
moves from the previous pose to its own in ``play time / speed rate`` seconds and then
holds it for ``pause / speed rate`` seconds; the motion is a loop, so the first step
moves from the last step's pose. Time 0 is the arrival at the first step's pose, the
gait's period is the loop's duration. Between poses the target is interpolated
linearly or with a cosine ease (``smooth``); the Robotis engine's own acceleration
profile ("ctrl inertial force") is not modelled.

Compliance (import): each page's ``compliance`` level L of an enabled servo becomes the
gait's compliance slope 2**L ticks (fact sheet section 7 [E]: 5 -> 32, the AX-12
default) for that ID. A level outside 1..7 (slopes 2..128, the AX-12's seven steps) on
a played page is refused, not clamped: the file then asks for something no AX-12 does.
When the played pages disagree on an ID (the Robotis walk: 6 on the ankles on its start
and stop pages, 5 on its loop pages), the ID gets the level in force for the longest
time of the loop (play and pause times after the speed rate, repeats included; a tie
goes to the level of the earlier page), and motion_to_gait reports that in one line.

Export writes the gait's timestamps (a matrix gait's own, else ``num_steps`` samples)
as steps of equal play time, 7 per page, pages chained by their next-page links into a
loop. Play times are rounded up to 8 ms and the page's speed rate (3 decimals) makes up
the difference, so the loop keeps the gait's period. Every page's compliance level of
an ID is log2 of the gait's slope for it, 5 (slope 32) for IDs without one.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evogait.gait import Gait, MatrixGait
from evogait.robot import default_robot
from evogait.robot.spec import RobotSpec
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import MotionFileError, write_text_atomic
from evogait.transfer.playback import (
    MAX_PERIOD_S,
    check_commands,
    check_period,
    keyframe_speed_shortfall,
)
from evogait.units import rad_to_ticks
from evogait.userfile import read_bytes, shown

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
_BOL, _EOL = r"(?:\A|(?<=[\r\n]))", r"(?=[\r\n]|\Z)"
_PAGE_END = re.compile(_BOL + r"[ \t]*page_end[ \t]*" + _EOL)
_PAGE_END_BYTES = re.compile((_BOL + r"[ \t]*page_end[ \t]*" + _EOL).encode())
_PAGE_START_BYTES = re.compile((_BOL + r"[ \t]*(page_begin|step=)").encode())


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


# ------------------------------------------------------------------ parsing
def parse_motion(
    text: str, source: str = "motion file", robot: RobotSpec | None = None
) -> MotionFile:
    """Parse the text of a .mtn file.

    Args:
      text: file content (a leading BOM is allowed; anything after the last
        ``page_end`` is ignored unless it starts another page).
      source: name used in error messages.
      robot: whose servos the slots of its IDs are (goal bounds, default ``enable``);
        None = the default robot.

    Returns:
      The motion file. Raises MotionFileError naming the line and the problem.
    """
    robot = robot or default_robot()
    goal_bounds = _slot_bounds(robot)
    text = text.lstrip(BOM)
    ends = list(_PAGE_END.finditer(text))
    if ends:
        tail = text[ends[-1].end() :]
        _check_tail(tail.encode("utf-8", "replace"), source)
        text = text[: ends[-1].end()]
    lines = LINE_END.split(text)  # LF, CRLF and CR alike, and nothing else
    header: dict[str, str] = {}
    pages: list[MotionPage] = []
    page: dict[str, object] | None = None
    ended = False
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()

        def fail(problem: str, number: int = number) -> MotionFileError:
            return MotionFileError(f"{source}: line {number}: {problem}")

        if not line:
            continue
        if ended:
            raise fail("text after the end marker '=#'")
        if line == "=#":
            if page is not None:
                raise fail("'=#' inside a page (missing page_end)")
            ended = True
            continue
        if line == "page_begin":
            if page is not None:
                raise fail("page_begin inside a page (missing page_end)")
            if len(pages) == MAX_PAGES:
                raise fail(f"more than {MAX_PAGES} pages")
            page = {"steps": []}
            continue
        if line == "page_end":
            if page is None:
                raise fail("page_end without page_begin")
            pages.append(_finish_page(page, fail))
            page = None
            continue
        key, sep, value = line.partition("=")
        if not sep:
            raise fail(f"expected key=value, got {line[:40]!r}")
        if page is None:
            if key not in ("type", "version", "enable", "motor_type"):
                raise fail(f"unknown header key {key!r}")
            header[key] = value
            continue
        if key == "step":
            steps: list[list[float]] = page["steps"]  # type: ignore[assignment]
            if len(steps) == STEPS_PER_PAGE:
                raise fail(f"more than {STEPS_PER_PAGE} steps in one page")
            steps.append(_step_numbers(value, goal_bounds, fail))
        elif key in ("name", "compliance", "play_param"):
            if key in page:
                raise fail(f"{key} given twice in one page")
            page[key] = value
        else:
            raise fail(f"unknown page key {key!r}")
    if page is not None:
        raise MotionFileError(f"{source}: file ends inside a page (missing page_end)")
    if header.get("type") != "motion":
        raise MotionFileError(f"{source}: type is {header.get('type')!r}, expected 'motion'")
    if "version" in header and header["version"] not in VERSIONS:
        raise MotionFileError(
            f"{source}: unsupported version {header['version'][:20]!r} "
            f"(reads {' and '.join(VERSIONS)})"
        )
    for number, entry in enumerate(pages, start=1):
        for what, link in (("next", entry.next_page), ("exit", entry.exit_page)):
            if link > len(pages):
                raise MotionFileError(
                    f"{source}: page {number} links to {what} page {link}, but the file has "
                    f"{len(pages)} pages"
                )

    def header_fail(problem: str) -> MotionFileError:
        return MotionFileError(f"{source}: {problem}")

    enable = _ints(
        header.get("enable", " ".join(_enable_flags(robot))), NUM_SLOTS, "enable", header_fail
    )
    motor_type = _ints(
        header.get("motor_type", "0 " * NUM_SLOTS), NUM_SLOTS, "motor_type", header_fail
    )
    return MotionFile(enable=enable, motor_type=motor_type, pages=tuple(pages))


def _finish_page(page: dict[str, object], fail: object) -> MotionPage:
    steps = np.asarray(page["steps"], dtype=float).reshape(-1, NUM_SLOTS + 2)
    compliance = _ints(
        str(page.get("compliance", f"{DEFAULT_COMPLIANCE} " * NUM_SLOTS)),
        NUM_SLOTS,
        "compliance",
        fail,
    )
    params = _numbers(str(page.get("play_param", "0 0 1 1.0 32")), 5, "play_param", fail)
    next_page, exit_page, repeat, speed_rate, inertial = params
    if not speed_rate > 0:
        raise fail(f"play_param speed rate must be positive, got {speed_rate:g}")  # type: ignore[operator]
    if not SPEED_RATE_MIN <= speed_rate <= SPEED_RATE_MAX:
        raise fail(  # type: ignore[operator]
            f"play_param speed rate {speed_rate:g} is outside {SPEED_RATE_MIN:g}.."
            f"{SPEED_RATE_MAX:g}"
        )
    if not (0 <= repeat <= MAX_REPEAT and repeat == int(repeat)):
        raise fail(  # type: ignore[operator]
            f"play_param repeat count must be a whole number 0..{MAX_REPEAT}, got {repeat:g}"
        )
    for what, link in (("next", next_page), ("exit", exit_page)):
        if not (0 <= link <= MAX_PAGES and link == int(link)):
            raise fail(  # type: ignore[operator]
                f"play_param {what} page must be a page number 0..{MAX_PAGES}, got {link:g}"
            )
    if not (-(2**31) <= inertial < 2**31 and inertial == int(inertial)):
        raise fail(f"play_param ctrl inertial force must be a whole number, got {inertial:g}")  # type: ignore[operator]
    return MotionPage(
        name=str(page.get("name", "")),
        compliance=compliance,
        next_page=int(next_page),
        exit_page=int(exit_page),
        repeat=int(repeat),
        speed_rate=float(speed_rate),
        inertial_force=int(inertial),
        poses=steps[:, :NUM_SLOTS],
        pauses_s=steps[:, NUM_SLOTS],
        times_s=steps[:, NUM_SLOTS + 1],
    )


def _numbers(value: str, count: int, what: str, fail: object) -> list[float]:
    parts = value.split()
    if len(parts) != count:
        raise fail(f"{what} needs {count} numbers, got {len(parts)}")  # type: ignore[operator]
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        raise fail(f"{what} holds a value that is not a number: {value[:60]!r}") from None  # type: ignore[operator]
    if not all(math.isfinite(n) for n in numbers):
        raise fail(f"{what} holds a NaN or infinite value")  # type: ignore[operator]
    return numbers


def _slot_ids(robot: RobotSpec) -> np.ndarray:
    """The slot (= bus ID) of each of the robot's servos, in its servo order."""
    ids = np.asarray(robot.servo_ids)
    if ids.max() >= NUM_SLOTS:
        raise MotionFileError(
            f"robot {robot.name} has servo IDs above {NUM_SLOTS - 1}, which a motion file "
            "cannot hold"
        )
    return ids


def _slot_bounds(robot: RobotSpec) -> list[tuple[int, int]]:
    """(lo, hi) goal position of each slot: the robot's tick limits, else 0..SLOT_MAX."""
    bounds = [(0, SLOT_MAX)] * NUM_SLOTS
    for slot, limits in zip(_slot_ids(robot), robot.tick_limits, strict=True):
        bounds[slot] = limits
    return bounds


def _enable_flags(robot: RobotSpec) -> list[str]:
    """The 26 ``enable`` flags: "1" for the robot's servo IDs, "0" for the other slots."""
    flags = ["0"] * NUM_SLOTS
    for slot in _slot_ids(robot):
        flags[slot] = "1"
    return flags


def _step_numbers(value: str, bounds: list[tuple[int, int]], fail: object) -> list[float]:
    """26 goal positions + pause + play time, each within its bounds."""
    numbers = _numbers(value, NUM_SLOTS + 2, "step", fail)
    for slot, goal in enumerate(numbers[:NUM_SLOTS]):
        low, top = bounds[slot]
        if not low <= goal <= top:
            raise fail(f"step goal position {goal:g} of ID {slot} is outside {low}..{top}")  # type: ignore[operator]
    for what, seconds in (("pause", numbers[NUM_SLOTS]), ("play", numbers[NUM_SLOTS + 1])):
        if not 0 <= seconds <= MAX_STEP_S:
            raise fail(f"step {what} time {seconds:g} s is outside 0..{MAX_STEP_S:g} s")  # type: ignore[operator]
    return numbers


def _ints(value: str, count: int, what: str, fail: object) -> tuple[int, ...]:
    numbers = _numbers(value, count, what, fail)
    if any(not -(2**31) <= n < 2**31 or n != int(n) for n in numbers):
        raise fail(f"{what} values must be whole numbers")  # type: ignore[operator]
    return tuple(int(n) for n in numbers)


def _check_tail(tail: bytes, source: str) -> None:
    """Bytes after the last page_end are ignored, unless they start another page."""
    if _PAGE_START_BYTES.search(tail):
        raise MotionFileError(f"{source}: file ends inside a page (missing page_end)")


def read_motion(path: str | os.PathLike[str], robot: RobotSpec | None = None) -> MotionFile:
    """Read and parse a .mtn file (UTF-8, with or without BOM) for ``robot``; see parse_motion.

    Read through the one bounded reader (``evogait.userfile``): a regular file of at most
    MAX_FILE_BYTES. Lines may end in LF, CRLF or CR. Bytes after the last ``page_end``
    are ignored without being decoded (stray bytes of hand-edited files); the rest must
    be UTF-8 text.
    """
    return motion_from_bytes(read_motion_bytes(path), shown(path), robot)


def read_motion_bytes(path: str | os.PathLike[str]) -> bytes:
    """The bytes of a motion file, through the one bounded reader of user files: a regular
    file (a FIFO or device is refused before it is opened) of at most MAX_FILE_BYTES."""
    return read_bytes(path, "motion file", MAX_FILE_BYTES, MotionFileError)


def motion_from_bytes(
    data: bytes, source: str = "motion file", robot: RobotSpec | None = None
) -> MotionFile:
    """Parse the bytes of a .mtn file (read_motion without the reading).

    Args:
      data: the file's bytes; those after the last ``page_end`` line are not decoded.
      source: name used in error messages.
      robot: whose servos the slots are; None = the default robot.

    Returns:
      The motion file. Raises MotionFileError naming the line and the problem.
    """
    ends = list(_PAGE_END_BYTES.finditer(data))
    if ends:
        _check_tail(data[ends[-1].end() :], source)
        data = data[: ends[-1].end()]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise MotionFileError(
            f"{source}: not a motion file (not UTF-8 text: byte 0x{data[error.start]:02x} at "
            f"offset {error.start})"
        ) from None
    return parse_motion(text, source=source, robot=robot)


# ------------------------------------------------------------------- import
def parse_page_range(spec: str, num_pages: int) -> tuple[int, int]:
    """'A-B' or 'A' -> (A, B), 1-based inclusive, checked against the file."""
    first, sep, last = spec.partition("-")
    try:
        a = int(first)
        b = int(last) if sep else a
    except ValueError:
        raise MotionFileError(
            f"`pages` {spec!r}: expected A-B with page numbers, e.g. 36-39"
        ) from None
    if not 1 <= a <= b:
        raise MotionFileError(f"`pages` {spec!r}: need 1 <= A <= B")
    if b > num_pages:
        raise MotionFileError(f"`pages` {spec!r}: the file has only {num_pages} pages")
    return a, b


def motion_keyframes(
    motion: MotionFile, first: int, last: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The loop of keyframes played by pages first..last.

    Returns:
      poses (K, 26), move_s (K,) and pause_s (K,) after applying each page's speed rate
      and repeat count. Raises MotionFileError if the pages hold no step.
    """
    played = motion.pages[first - 1 : last]
    # Sizes and duration first, from the page headers: nothing big is built for a
    # file that asks for too much.
    num_keys = sum(page.repeat * len(page.poses) for page in played)
    if num_keys == 0:
        raise MotionFileError(f"pages {first}-{last} hold no step")
    if num_keys > MAX_KEYFRAMES:
        raise MotionFileError(
            f"pages {first}-{last} play {num_keys} steps (repeats included); the most is "
            f"{MAX_KEYFRAMES}"
        )
    total_s = sum(
        page.repeat * float((page.times_s + page.pauses_s).sum()) / page.speed_rate
        for page in played
    )
    if not total_s > 0:
        raise MotionFileError(f"pages {first}-{last} last 0 s (every play and pause time is 0)")
    if not TICK_S <= total_s <= MAX_LOOP_S:
        raise MotionFileError(
            f"pages {first}-{last} last {total_s:.6g} s (repeats and speed rates included); "
            f"a motion must last {TICK_S:g}..{MAX_LOOP_S:g} s"
        )
    poses, moves, pauses = [], [], []
    for page in played:
        for _ in range(page.repeat):
            poses.append(page.poses)
            moves.append(page.times_s / page.speed_rate)
            pauses.append(page.pauses_s / page.speed_rate)
    move_s, pause_s = np.concatenate(moves), np.concatenate(pauses)
    return np.concatenate(poses), move_s, pause_s


def sample_keyframes(
    poses: np.ndarray,
    move_s: np.ndarray,
    pause_s: np.ndarray,
    times_s: np.ndarray,
    interpolation: str = "linear",
) -> np.ndarray:
    """Targets of the looped keyframe motion at given times.

    Args:
      poses: (K, n) keyframe poses; keyframe k is reached after move_s[k].
      move_s: (K,) move time into keyframe k (keyframe 0 moves from keyframe K-1).
      pause_s: (K,) hold time after keyframe k.
      times_s: (m,) times, 0 = arrival at keyframe 0; wrapped into one loop.
      interpolation: "linear" or "smooth" (cosine ease in and out).

    Returns:
      (m, n) targets.
    """
    if interpolation not in INTERPOLATIONS:
        raise MotionFileError(f"unknown interpolation {interpolation!r}; choose {INTERPOLATIONS}")
    num_keys = len(poses)
    # Segments of the loop starting at arrival at key 0: hold 0, move 0->1, hold 1, ...,
    # move (K-1)->0.
    starts, ends, durations = [], [], []
    for k in range(num_keys):
        starts.append(poses[k])
        ends.append(poses[k])
        durations.append(pause_s[k])
        nxt = (k + 1) % num_keys
        starts.append(poses[k])
        ends.append(poses[nxt])
        durations.append(move_s[nxt])
    durations_a = np.asarray(durations, dtype=float)
    bounds = np.concatenate([[0.0], np.cumsum(durations_a)])
    total = bounds[-1]
    t = np.mod(np.asarray(times_s, dtype=float), total)
    seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(durations_a) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(durations_a[seg] > 0, (t - bounds[seg]) / durations_a[seg], 1.0)
    u = np.clip(u, 0.0, 1.0)
    if interpolation == "smooth":
        u = 0.5 - 0.5 * np.cos(np.pi * u)
    a, b = np.asarray(starts)[seg], np.asarray(ends)[seg]
    return a + (b - a) * u[:, None]


def motion_compliance(
    motion: MotionFile, first: int, last: int, servo_ids: tuple[int, ...]
) -> tuple[dict[int, int], str | None]:
    """Compliance slope per servo ID played by pages first..last (module docstring).

    Args:
      motion: parsed file.
      first, last: page range, 1-based inclusive.
      servo_ids: IDs (= slots) to read, e.g. the robot's enabled servos.

    Returns:
      ({ID: slope 2**level}, warning): the warning is one line naming the IDs on which
      the played pages disagree and the level each got, or None if they agree. Raises
      MotionFileError for a level outside 1..7 on a played page.
    """
    played = [
        (number, page)
        for number, page in enumerate(motion.pages[first - 1 : last], start=first)
        if page.repeat > 0 and len(page.poses)
    ]
    slopes: dict[int, int] = {}
    mixed: list[tuple[int, int]] = []  # (ID, level chosen) where the pages disagree
    for sid in servo_ids:
        held_s: dict[int, float] = {}  # level -> seconds of the loop, first page first
        for number, page in played:
            level = page.compliance[sid]
            if level not in COMPLIANCE_LEVELS:
                raise MotionFileError(
                    f"page {number}: compliance level {level} of ID {sid} is outside "
                    f"{COMPLIANCE_LEVELS[0]}..{COMPLIANCE_LEVELS[-1]} (AX-12 slopes 2..128)"
                )
            seconds = page.repeat * float((page.times_s + page.pauses_s).sum()) / page.speed_rate
            held_s[level] = held_s.get(level, 0.0) + seconds
        if not held_s:
            continue
        level = max(held_s, key=lambda lv: held_s[lv])  # the earliest of equal times
        slopes[sid] = 2**level
        if len(held_s) > 1:
            mixed.append((sid, level))
    if not mixed:
        return slopes, None
    return slopes, (
        f"pages {first}-{last} disagree on the compliance of IDs "
        f"{', '.join(str(sid) for sid, _ in mixed)}; each ID gets the level held longest "
        f"in the loop: {', '.join(f'ID {sid} level {level}' for sid, level in mixed)}"
    )


def motion_to_gait(
    motion: MotionFile,
    first: int,
    last: int,
    calibration: Calibration,
    step_ms: float | None = None,
    interpolation: str = "linear",
    warn_fn: Callable[[str], None] | None = None,
) -> MatrixGait:
    """Turn motion pages into a periodic matrix gait in ax12 (simulator) units.

    The gait is for the calibration's robot: the slots of its servo IDs are read, robot
    ticks mapped back to simulated joint angles through the calibration. IDs whose value
    changes become the gait's motors, constant ones are held; IDs disabled in the file's
    ``enable`` flags keep the ready pose. Every enabled ID carries the pages' compliance
    slope (motion_compliance; disabled IDs keep the simulator's default).

    Args:
      motion: parsed file.
      first, last: page range, 1-based inclusive.
      calibration: the robot's calibration (robot ticks -> joint angles).
      step_ms: time grid of the gait in ms; None = the keyframes themselves when they
        are equally spaced and have no pauses (linear only), else 8 ms.
      interpolation: "linear" or "smooth".
      warn_fn: receives the one-line warning when the pages disagree on a compliance
        level; None = not reported.

    Returns:
      A MatrixGait whose period is the loop's duration.
    """
    spec = calibration.spec
    slots = _slot_ids(spec)
    poses, move_s, pause_s = motion_keyframes(motion, first, last)
    total_s = float((move_s + pause_s).sum())
    uniform = (
        interpolation == "linear"
        and not (pause_s > 0).any()
        and np.allclose(move_s, move_s[0], rtol=0, atol=1e-9)
    )
    if step_ms is None and uniform:
        robot = poses[:, slots]
    else:
        grid_ms = 8.0 if step_ms is None else float(step_ms)
        if not (grid_ms > 0 and math.isfinite(grid_ms)):
            raise MotionFileError(f"`step_ms` must be a positive number of ms, got {grid_ms:g}")
        num = max(1, math.floor(total_s * 1000.0 / grid_ms + 0.5))
        if num > MAX_TIMESTAMPS:
            raise MotionFileError(
                f"a {total_s:.3f} s motion at `step_ms` {grid_ms:g} needs {num} timestamps; "
                f"the most is {MAX_TIMESTAMPS}: raise `step_ms`"
            )
        grid = np.arange(num) * total_s / num
        robot = sample_keyframes(poses, move_s, pause_s, grid, interpolation)[:, slots]
    # (T, num_servos) simulator ax12 units, the robot's servo order
    sim_ticks = rad_to_ticks(calibration.to_rad(robot), robot=spec)
    column = dict(zip(spec.servo_ids, sim_ticks.T, strict=True))
    enabled = [sid for sid in spec.servo_ids if motion.enable[sid]]
    if not enabled:
        raise MotionFileError(f"the file enables none of the servo IDs {spec.id_text}")
    moving = [sid for sid in enabled if np.ptp(column[sid]) > 1e-9]
    driven = moving or enabled
    hold = {sid: float(column[sid][0]) for sid in enabled if sid not in driven}
    table = np.stack([column[sid] for sid in driven])
    compliance, mixed = motion_compliance(motion, first, last, tuple(enabled))
    if mixed and warn_fn is not None:
        warn_fn(mixed)
    try:
        return MatrixGait(
            table=table,
            motor_ids=tuple(driven),
            units="ax12",
            period_s=total_s,
            hold=hold,
            robot=spec.name,
            compliance=compliance,
        )
    except ValueError as error:  # a gait the representation refuses
        raise MotionFileError(f"pages {first}-{last}: not a valid gait: {error}") from None


# ------------------------------------------------------------------- export
@dataclass(frozen=True)
class MotionExport:
    """A gait made into RoboPlus Motion text, with what the exporter checked.

    Attributes:
      text: the file text, BOM first, '=#' last.
      ticks: (num_steps, num_servos) goal positions of the keyframes, the robot's servo
        order.
      step_s: true time from one keyframe to the next, in s.
      num_clamped: keyframe goals clipped into the limits by ``clamp``.
      speed_warning: one line if a servo at the speed cap cannot reach a keyframe in
        time (as play and cm530-c warn), else None.
    """

    text: str
    ticks: np.ndarray
    step_s: float
    num_clamped: int
    speed_warning: str | None


def motion_export(
    gait: Gait,
    calibration: Calibration,
    num_steps: int | None = None,
    first_page: int = 1,
    name: str = "evogait",
    clamp: bool = False,
) -> MotionExport:
    """RoboPlus Motion text for a gait, every goal through ``check_commands``.

    Args:
      gait: the gait; a MatrixGait keeps its own timestamps. Its compliance slopes
        become each page's levels (log2 of the slope; 5 for IDs without one).
      calibration: of the gait's robot (another robot's is refused): maps joint angles
        to robot ticks and holds the limits. Its robot's servo IDs are the slots enabled
        and written; the other slots of the 26 stay 0.
      num_steps: keyframes per cycle for non-matrix gaits (default 32).
      first_page: page number of the gait's first page (earlier pages are left empty).
      name: page name prefix.
      clamp: clip targets into the limits instead of refusing the gait (non-finite
        targets are refused regardless).

    Returns:
      The export. Raises LimitError naming servo and time (nothing is produced),
      CalibrationError for a calibration of another robot, or MotionFileError /
      HardwareError for steps, pages or times out of bounds.
    """
    calibration.check_robot(gait.spec)
    spec = calibration.spec
    slots = _slot_ids(spec)
    if isinstance(gait, MatrixGait) and num_steps is None:
        num_steps = gait.num_timestamps
    num_steps = DEFAULT_EXPORT_STEPS if num_steps is None else int(num_steps)
    if num_steps < 1:
        raise MotionFileError(f"`steps` must be at least 1, got {num_steps}")
    num_pages = math.ceil(num_steps / STEPS_PER_PAGE)
    if first_page < 1 or first_page + num_pages - 1 > MAX_PAGES:
        raise MotionFileError(
            f"{num_steps} keyframes need {num_pages} pages from page {first_page}; "
            f"a motion file holds {MAX_PAGES}"
        )
    check_period(gait.period_s)
    # Equal play times in whole 8 ms ticks; the speed rate restores the true step time.
    step_s = gait.period_s / num_steps
    written_s = max(1, math.ceil(step_s / TICK_S - 1e-9)) * TICK_S
    rate = round(written_s / step_s, 3)
    if written_s > MAX_STEP_S or not SPEED_RATE_MIN <= rate <= SPEED_RATE_MAX:
        raise MotionFileError(
            f"a step of {step_s * 1000:.6g} ms does not fit a motion file (play time at most "
            f"{MAX_STEP_S:g} s, speed rate {SPEED_RATE_MIN:g}..{SPEED_RATE_MAX:g}): change `steps`"
        )
    times = np.arange(num_steps) * gait.period_s / num_steps
    with np.errstate(all="ignore"):  # NaN/inf targets are reported by check_commands
        raw = np.floor(calibration.to_ticks(gait.joint_targets(times)) + 0.5)
    ticks, num_clamped = check_commands(
        raw, None, calibration, times, period_s=gait.period_s, clamp=clamp, clamp_hint=True
    )
    lines = [
        "type=motion",
        "version=1.01",
        "enable=" + " ".join(_enable_flags(spec)),
        "motor_type=" + " ".join(["0"] * NUM_SLOTS),
    ]
    compliance = " ".join([str(DEFAULT_COMPLIANCE)] * NUM_SLOTS)
    levels = [DEFAULT_COMPLIANCE] * NUM_SLOTS
    for sid, slope in (gait.compliance or {}).items():
        levels[sid] = _compliance_level(slope)
    gait_compliance = " ".join(map(str, levels))
    last_page = first_page + num_pages - 1
    for number in range(1, max(last_page, 1) + 1):
        lines.append("page_begin")
        if number < first_page:
            lines += ["name=", f"compliance={compliance}", "play_param=0 0 1 1.0 32", "page_end"]
            continue
        part = number - first_page
        nxt = number + 1 if number < last_page else first_page
        label = name if num_pages == 1 else f"{name} {part + 1}/{num_pages}"
        lines += [
            f"name={label}",
            f"compliance={gait_compliance}",
            f"play_param={nxt} 0 1 {_rate_text(rate)} {DEFAULT_INERTIAL_FORCE}",
        ]
        for row in range(part * STEPS_PER_PAGE, min(num_steps, (part + 1) * STEPS_PER_PAGE)):
            goals = np.zeros(NUM_SLOTS, dtype=int)
            goals[slots] = ticks[row]
            lines.append("step=" + " ".join(map(str, goals.tolist())) + f" 0.000 {written_s:.3f}")
        lines.append("page_end")
    lines.append("=#")
    warning = keyframe_speed_shortfall(
        ticks,
        np.full(num_steps, step_s),
        calibration.speed_cap,
        f"but the speed cap is {calibration.speed_cap} ({calibration.source})",
        spec,
    )
    return MotionExport(
        text=BOM + "\n".join(lines) + "\n",
        ticks=ticks,
        step_s=step_s,
        num_clamped=num_clamped,
        speed_warning=warning,
    )


def _compliance_level(slope: int) -> int:
    """RoboPlus level of an AX-12 compliance slope: log2, checked to be 1..7."""
    level = int(slope).bit_length() - 1
    if 2**level != slope or level not in COMPLIANCE_LEVELS:
        # Gait validates its slopes; this guards the file against anything else.
        raise MotionFileError(f"compliance slope {slope} is not one of 2, 4, ..., 128")
    return level


def _rate_text(rate: float) -> str:
    """Speed rate with 1 to 3 decimals, as RoboPlus writes it ("1.0", "2.7", "1.024")."""
    text = f"{rate:.3f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def write_motion(
    gait: Gait,
    path: str | os.PathLike[str],
    calibration: Calibration,
    num_steps: int | None = None,
    first_page: int = 1,
    name: str = "evogait",
    clamp: bool = False,
    force: bool = False,
) -> Path:
    """Write a gait as a RoboPlus Motion file, atomically; see motion_export."""
    text = motion_export(gait, calibration, num_steps, first_page, name, clamp).text
    return write_text_atomic(path, text, force=force)
