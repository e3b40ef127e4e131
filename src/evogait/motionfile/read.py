"""Reading a RoboPlus Motion (.mtn) file: bytes -> checked pages (``MotionFile``).

Reading accepts what real RoboPlus installs write: version 1.00 or 1.01, with or
without a BOM, with or without ``=#``; anything after the last ``page_end`` (blanks,
stray bytes) is ignored, unless it starts another page (a truncated file). What
protects the robot stays strict: goal positions within the tick limits (0..1023) for
the robot's servo IDs (Type A: 1..18; the 26 slots stay RoboPlus' IDs 0..25), at most 7
steps per page and 255 pages, page links to pages of the file, and bounds on times,
speed rates and repeat counts (``MAX_STEP_S`` etc. in ``evogait.motionfile.format``) so
that no file can ask for a motion longer than ``MAX_LOOP_S`` or for more than
``MAX_KEYFRAMES`` keyframes; all checked before any array is built.
"""

import math
import os
import re

import numpy as np

from evogait.motionfile.errors import MotionFileError
from evogait.motionfile.format import (
    BOM,
    DEFAULT_COMPLIANCE,
    LINE_END,
    MAX_FILE_BYTES,
    MAX_PAGES,
    MAX_REPEAT,
    MAX_STEP_S,
    NUM_SLOTS,
    SPEED_RATE_MAX,
    SPEED_RATE_MIN,
    STEPS_PER_PAGE,
    VERSIONS,
    MotionFile,
    MotionPage,
    enable_flags,
    slot_bounds,
)
from evogait.robot import default_robot
from evogait.robot.spec import RobotSpec
from evogait.userfile import read_bytes, shown

_BOL, _EOL = r"(?:\A|(?<=[\r\n]))", r"(?=[\r\n]|\Z)"
_PAGE_END = re.compile(_BOL + r"[ \t]*page_end[ \t]*" + _EOL)
_PAGE_END_BYTES = re.compile((_BOL + r"[ \t]*page_end[ \t]*" + _EOL).encode())
_PAGE_START_BYTES = re.compile((_BOL + r"[ \t]*(page_begin|step=)").encode())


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
    goal_bounds = slot_bounds(robot)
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
        header.get("enable", " ".join(enable_flags(robot))), NUM_SLOTS, "enable", header_fail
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
