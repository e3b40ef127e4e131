"""A steering set written into the walking blocks of a user's stock motion file.

``evogait export --format mtn-set --base MY.mtn --out NEW.mtn [--set SPEC]`` copies MY.mtn
byte for byte (BOM, version line, line ends, names, every other page, the bytes after
the last page) and replaces only the twelve pages of each of the six walking blocks
(``steer.gaitset.STOCK_BLOCKS``) with the set's gait of that role, so that a Task
program or the RC-100 that plays page 32 starts the set's forward walk and stopping it
(Motion Page 0) ends it in the ready pose of page 31, which is kept as it is.

The stock page map, checked page by page in the stock ``BIO_PRM_HumanoidTypeA_en.mtn``
(cybercomgroup/Thesis_Bioloid@cebe066, SHA-256 e28ada1e...8557: ``version=1.01``, UTF-8
BOM, LF line ends, 255 pages, ``=#`` last). Page 31 "Walk Ready": one step of 1.000 s,
speed rate 1.0, links 0 0. The forward block (``play_param`` = next exit repeat rate
inertial force; every page 7 steps of play time 0.080 s, pause 0, repeat 1, force 5):

    page name  next exit rate  first / last step
    32  F_S_L   33   33  2.1   6 ticks from page 31's pose
    33  -       38   42  2.1   7 ticks from page 38's first
    34  F_S_R   35   35  2.1   6 ticks from page 31's pose
    35  -       36   40  2.1   7 ticks from page 36's first
    36  F_M_L   37   37  2.7   the loop 36-39: 28 steps, 0.830 s
    37  -       38   42  2.7
    38  F_M_R   39   39  2.7
    39  -       36   40  2.7
    40  F_E_L   41   41  2.1
    41  -        0    0  2.1   ends exactly in page 31's pose
    42  F_E_R   43   43  2.1
    43  -        0    0  2.1   ends exactly in page 31's pose

Read as halves of a cycle: the loop's first pair (M_L) is phase 0-0.5, its second (M_R)
0.5-1. Every even page goes on (next and exit) to the odd page after it. A pair that
ends at phase 0.5 (S_L, M_L) goes on to M_R, one that ends at phase 0 (S_R, M_R) to
M_L; its exit is the end pair that starts there: E_R (starts at 0.5) after S_L and M_L,
E_L (starts at 0) after S_R and M_R. The backward block (44-55) has the same links; turn
left (56-67) and sidestep left (80-91) stop only through E_R (the odd pages of S_R and M_R
exit to M_L: 59, 63 -> 60; 83, 87 -> 84), turn right (68-79) and sidestep right (92-103)
only through E_L (69, 73 -> 74; 93, 97 -> 98). Compliance: 7 on IDs 1-2, 6 on IDs 15-18
but 5 there on the forward and backward loop pages. A stop (Motion Page 0) is taken at
the end of the page playing; from then on the engine follows exit links until one is 0
(page 63 exits to 60, whose own next would loop): ``follow_links``.

What is written, pair by pair (``steer.pieces``, the pieces the simulator checks; P the
gait's period): S_R = entry ramp (ready -> mean pose) + fade-in cycle from phase 0; S_L
the same with the fade-in cycle from phase 0.5 (the gait shifted by half a cycle);
M_L = the loop from phase 0 to 0.5, M_R from 0.5 to 1; E_L = fade-out cycle from phase 0
+ exit ramp (mean -> ready); E_R the same from phase 0.5. So each pair continues where
every page linking to it ends. Links are the stock's (``stock_links``), names the base's
own name lines; compliance the gait's levels (log2 of its slopes, 5 elsewhere).

Step times: 7 steps per page, each written as play time 0.080 s (as the stock), the
page's speed rate (0.080 / h, 3 decimals) makes a step last h: loop pairs h = P / 28
(28 keyframes a cycle, as the stock loop; a gait of the stock's period gets rate 2.7);
start pairs 14 keyframes at h, 2h, ..., 14h = entry + P - P / 28 (the move into the loop
page's first keyframe takes that page's P / 28); end pairs keyframes at h - P / 28, ...,
14h - P / 28 = P + exit, the ready pose. A straight move between keyframes is never
faster than the pieces themselves (the ramps plan for 0.9 x the cap), and every move,
the first of each page from each page linking to it (and from page 31 into the start
pages) included, is checked against the calibration's speed cap
(``transfer.playback.keyframe_speed_shortfall``): a lag is one warning line.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evogait.atomic import atomic_write_bytes
from evogait.motionfile.errors import MotionFileError
from evogait.motionfile.format import (
    DEFAULT_COMPLIANCE,
    DEFAULT_INERTIAL_FORCE,
    LINE_END,
    NUM_SLOTS,
    SPEED_RATE_MAX,
    SPEED_RATE_MIN,
    STEPS_PER_PAGE,
    MotionFile,
)
from evogait.motionfile.read import motion_from_bytes, read_motion_bytes
from evogait.outputs import check_output
from evogait.steer.gaitset import READY_PAGE, ROLES, STOCK_BLOCKS, GaitSet
from evogait.steer.pieces import gait_pieces, to_ticks
from evogait.steer.timeline import Loop, ready_pose, speed_cap_rad_s
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import keyframe_speed_shortfall
from evogait.userfile import shown

PARTS = ("S_L", "S_R", "M_L", "M_R", "E_L", "E_R")
"""The six page pairs of a block, in page order (the pair ``k`` starts at first + 2k)."""
STOPS = {
    "forward": ("E_L", "E_R"),
    "backward": ("E_L", "E_R"),
    "turn-left": ("E_R",),
    "turn-right": ("E_L",),
    "side-left": ("E_R",),
    "side-right": ("E_L",),
}
"""The end pairs through which each role's stock block stops."""
LAST_PAGE = STOCK_BLOCKS[ROLES[-1]].last
"""The last page written (103); a base needs at least this many pages."""
WRITTEN_STEP_S = 0.080
"""Play time written on every step (10 engine ticks, as the stock walking pages)."""
LOOP_KEYFRAMES = 4 * STEPS_PER_PAGE
"""Keyframes of one cycle on the loop pages (28)."""
PAIR_STEPS = 2 * STEPS_PER_PAGE
_FILL = 512
"""Goal of the slots of no servo where the base's page 31 has no step (the stock's)."""
_LINE_END = re.compile(LINE_END.pattern.encode())
# A page's name line: LF, CRLF and CR line ends alike (as the reader splits lines).
_NAME = re.compile(r"(?:\A|(?<=[\r\n]))[ \t]*name=[^\r\n]*")


def stock_links(role: str) -> dict[int, tuple[int, int]]:
    """Page -> (next, exit) of the stock block of ``role`` (module docstring)."""
    first = STOCK_BLOCKS[role].first
    at = {part: first + 2 * k for k, part in enumerate(PARTS)}
    links = {}
    for part, page in at.items():
        links[page] = (page + 1, page + 1)
        if part.startswith("E"):
            links[page + 1] = (0, 0)
            continue
        at_half = part.endswith("L")  # ends at phase 0.5: the right half follows
        onward = at["M_R" if at_half else "M_L"]
        end = "E_R" if at_half else "E_L"
        links[page + 1] = (onward, at[end] if end in STOPS[role] else onward)
    return links


def follow_links(motion: MotionFile, start: int, stop_after: int) -> list[int]:
    """The pages the motion engine plays from ``start`` when a stop is asked during the
    ``stop_after``-th page: next links (each page ``repeat`` times) until then, exit
    links after it, until a link is 0."""
    played, page, stopping = [], start, False
    while page:
        if len(played) > stop_after + 2 * len(motion.pages):
            raise MotionFileError(f"pages from {start}: the exit links never reach page 0")
        entry = motion.pages[page - 1]
        played += [page] * max(1, entry.repeat)
        stopping = stopping or len(played) >= stop_after
        page = entry.exit_page if stopping else entry.next_page
    return played


class _HalfOn:
    """A gait played from half its cycle on (``Loop`` needs period_s and joint_targets)."""

    def __init__(self, gait) -> None:  # noqa: ANN001
        self.gait, self.period_s = gait, float(gait.period_s)

    def joint_targets(self, times_s: np.ndarray) -> np.ndarray:
        return self.gait.joint_targets(np.asarray(times_s, float) + 0.5 * self.period_s)


@dataclass(frozen=True)
class Pair:
    """Two chained pages of a block: 14 keyframes ``ticks`` (robot ticks, the robot's
    servo order) at ``times_s`` within the pair's pieces, each reached in ``step_s``."""

    part: str
    times_s: np.ndarray
    step_s: float
    ticks: np.ndarray


def _played(pieces: tuple, times: np.ndarray, num_servos: int) -> np.ndarray:
    """Targets of pieces laid end to end, at times from the first one's start."""
    starts = np.cumsum([0.0] + [p.duration_s for p in pieces[:-1]])
    index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(pieces) - 1)
    out = np.empty((len(times), num_servos))
    for k in np.unique(index):
        rows = index == k
        out[rows] = pieces[k].targets(np.clip(times[rows] - starts[k], 0.0, pieces[k].duration_s))
    return out


def block_pairs(role: str, gait, calibration: Calibration) -> dict[str, Pair]:  # noqa: ANN001
    """The six pairs of ``role``'s block (module docstring), through the safety gate."""
    pieces = gait_pieces(role, gait, speed_cap_rad_s(calibration.speed_cap))
    period, mean = float(gait.period_s), pieces.loop.mean
    half = _HalfOn(gait)
    fade_in_half = Loop(half, 1, period, 0.0, mean, f"{role} fade in from phase 0.5")
    fade_out_half = Loop(half, 1, 0.0, period, mean, f"{role} fade out from phase 0.5")
    d = period / LOOP_KEYFRAMES
    k = np.arange(1, PAIR_STEPS + 1, dtype=float)
    h_start = (pieces.entry.duration_s + period - d) / PAIR_STEPS
    h_end = (period + pieces.exit.duration_s + d) / PAIR_STEPS
    plans = {
        "S_L": ((pieces.entry, fade_in_half), k * h_start, h_start),
        "S_R": ((pieces.entry, pieces.fade_in), k * h_start, h_start),
        "M_L": ((pieces.loop,), (k - 1) * d, d),
        "M_R": ((pieces.loop,), (k - 1 + PAIR_STEPS) * d, d),
        "E_L": ((pieces.fade_out, pieces.exit), k * h_end - d, h_end),
        "E_R": ((fade_out_half, pieces.exit), k * h_end - d, h_end),
    }
    first = STOCK_BLOCKS[role].first
    pairs = {}
    for n, part in enumerate(PARTS):
        chain, times, step_s = plans[part]
        targets = _played(chain, times, gait.spec.num_servos)
        try:
            ticks = to_ticks(targets, calibration, times)
        except LimitError as error:
            pages = f"{first + 2 * n}-{first + 2 * n + 1}"
            raise LimitError(f"{role} {part} (pages {pages}): {error}") from None
        pairs[part] = Pair(part, times, float(step_s), ticks)
    return pairs


@dataclass(frozen=True)
class WrittenPage:
    """One page written: its role, pair, 7 keyframes, step time and stock links."""

    role: str
    part: str
    ticks: np.ndarray
    step_s: float
    next_page: int
    exit_page: int

    @property
    def speed_rate(self) -> float:
        return round(WRITTEN_STEP_S / self.step_s, 3)


@dataclass(frozen=True)
class MotionSet:
    """The new file's bytes, its written pages, warnings (one line each) and a summary."""

    data: bytes
    pages: dict[int, WrittenPage]
    warnings: tuple[str, ...]
    summary: str


def split_pages(data: bytes) -> list[tuple[int, int, bytes]]:
    """(start, end, line end) of every page of a motion file's bytes: from the start of
    its ``page_begin`` line to the end of its ``page_end`` line, that line's end not
    included; the line end is the one of its ``page_begin`` line."""
    spans, start, eol, pos = [], None, b"\n", 0
    for match in _LINE_END.finditer(data + b"\n"):
        body, end = data[pos : match.start()], match.start()
        word = body.strip(b" \t")
        if word == b"page_begin" and start is None:
            start, eol = pos, match.group()
        elif word == b"page_end" and start is not None:
            spans.append((start, end, eol))
            start = None
        pos = match.end()
    return spans


def _level(slope: int) -> int:
    level = int(slope).bit_length() - 1
    if 2**level != slope or not 1 <= level <= 7:
        raise MotionFileError(f"compliance slope {slope} is not one of 2, 4, ..., 128")
    return level


def _rate_text(rate: float) -> str:
    text = f"{rate:.3f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _page_text(
    page: WrittenPage, name: str, compliance: str, fill: np.ndarray, slots: np.ndarray, eol: str
) -> str:
    """The text of a written page: ``name`` (the base's line), 7 steps, no line end."""
    rate = page.speed_rate
    if not SPEED_RATE_MIN <= rate <= SPEED_RATE_MAX:
        raise MotionFileError(
            f"{page.role}: a step of {page.step_s * 1000:.4g} ms needs speed rate {rate:g}, "
            f"outside {SPEED_RATE_MIN:g}..{SPEED_RATE_MAX:g} (the gait's period is too long "
            "or too short for a motion page)"
        )
    lines = [
        "page_begin",
        name,
        f"compliance={compliance}",
        f"play_param={page.next_page} {page.exit_page} 1 {_rate_text(rate)} "
        f"{DEFAULT_INERTIAL_FORCE}",
    ]
    for row in page.ticks:
        goals = fill.copy()
        goals[slots] = row
        lines.append("step=" + " ".join(map(str, goals.tolist())) + f" 0.000 {WRITTEN_STEP_S:.3f}")
    return eol.join([*lines, "page_end"])


def _speed_warning(
    pages: dict[int, WrittenPage], ready: np.ndarray, calibration: Calibration
) -> str | None:
    """The first move (page order) a servo at the speed cap cannot make in time."""
    into: dict[int, set[int]] = {number: set() for number in pages}
    for number, page in pages.items():
        for target in (page.next_page, page.exit_page):
            if target in into:
                into[target].add(number)
    for role in ROLES:
        for part in ("S_L", "S_R"):
            into[STOCK_BLOCKS[role].first + 2 * PARTS.index(part)].add(READY_PAGE)
    found = []
    for number in sorted(pages):
        page = pages[number]
        gaps = np.array([np.inf] + [page.step_s] * len(page.ticks))
        for source in sorted(into[number]):
            before = ready if source == READY_PAGE else pages[source].ticks[-1]
            line = keyframe_speed_shortfall(
                np.vstack([before, page.ticks]),
                gaps,
                calibration.speed_cap,
                f"after page {source}, but the speed cap is {calibration.speed_cap} "
                f"({calibration.source})",
                calibration.spec,
            )
            if line:
                found.append(f"page {number}: {line}")
    if not found:
        return None
    return found[0] + (f" (and {len(found) - 1} more moves)" if len(found) > 1 else "")


def motion_set(
    base_path: str | os.PathLike[str], gaits: GaitSet, calibration: Calibration
) -> MotionSet:
    """The base file with its walking blocks holding ``gaits`` (module docstring)."""
    calibration.check_robot(gaits.spec)
    spec = calibration.spec
    slots = np.asarray(spec.servo_ids)
    if slots.max() >= NUM_SLOTS:
        raise MotionFileError(f"robot {spec.name} has servo IDs a motion file cannot hold")
    # The base is read once, through the one bounded reader, and its bytes reused.
    data = read_motion_bytes(base_path)
    base = motion_from_bytes(data, shown(base_path), spec)
    if len(base.pages) < LAST_PAGE:
        raise MotionFileError(
            f"{base_path}: has {len(base.pages)} pages; a stock Type A motion file has the "
            f"walking blocks 32-{LAST_PAGE} (fact sheet section 11)"
        )
    off = [sid for sid in spec.servo_ids if not base.enable[sid]]
    if off:
        raise MotionFileError(
            f"{base_path}: enables no servo ID {', '.join(map(str, off))}, which the set moves"
        )
    spans = split_pages(data)
    if len(spans) != len(base.pages):
        raise MotionFileError(
            f"{base_path}: its {len(base.pages)} pages cannot be told apart byte for byte "
            f"(found {len(spans)} page_begin..page_end spans); save it again with RoboPlus"
        )
    ready_page = base.pages[READY_PAGE - 1]
    fill = np.full(NUM_SLOTS, _FILL, dtype=int)
    if len(ready_page.poses):
        fill = ready_page.poses[-1].astype(int)
        ready = fill[slots]
    else:
        ready = to_ticks(ready_pose(spec)[None], calibration)[0]
    pages: dict[int, WrittenPage] = {}
    compliance: dict[str, str] = {}
    for role in ROLES:
        gait = gaits[role]
        levels = [DEFAULT_COMPLIANCE] * NUM_SLOTS
        for sid, slope in (gait.compliance or {}).items():
            levels[sid] = _level(slope)
        compliance[role] = " ".join(map(str, levels))
        links = stock_links(role)
        first = STOCK_BLOCKS[role].first
        for n, (part, pair) in enumerate(block_pairs(role, gait, calibration).items()):
            for half in (0, 1):
                number = first + 2 * n + half
                rows = pair.ticks[half * STEPS_PER_PAGE : (half + 1) * STEPS_PER_PAGE]
                pages[number] = WrittenPage(role, part, rows, pair.step_s, *links[number])
    relinked = [
        number
        for number, page in pages.items()
        if (base.pages[number - 1].next_page, base.pages[number - 1].exit_page)
        != (page.next_page, page.exit_page)
    ]
    out, pos = [], 0
    for number, (start, end, eol) in enumerate(spans, start=1):
        if number not in pages:
            continue
        raw = data[start:end].decode("utf-8")
        name = _NAME.search(raw)
        name_line = name.group().lstrip(" \t").rstrip("\r") if name else "name="
        page = pages[number]
        text = _page_text(page, name_line, compliance[page.role], fill, slots, eol.decode())
        out += [data[pos:start], text.encode("utf-8")]
        pos = end
    new = b"".join([*out, data[pos:]])
    _verify(new, base, pages, spec, str(base_path))
    warnings = []
    if relinked:
        warnings.append(
            f"{base_path}: the links of {len(relinked)} page(s) of the walking blocks (first "
            f"page {relinked[0]}) differ from the stock file's; written with the stock links"
        )
    lag = _speed_warning(pages, ready, calibration)
    if lag:
        warnings.append(lag)
    roles = "; ".join(
        f"{role} {STOCK_BLOCKS[role].first}-{STOCK_BLOCKS[role].last} ({gaits.sources[role]}, "
        f"loop {STOCK_BLOCKS[role].loop[0]}-{STOCK_BLOCKS[role].loop[1]} at rate "
        f"{_rate_text(pages[STOCK_BLOCKS[role].loop[0]].speed_rate)})"
        for role in ROLES
    )
    summary = (
        f"{len(pages)} walking pages of set {gaits.name}: {roles}; "
        f"{len(base.pages) - len(pages)} other pages kept byte for byte"
    )
    return MotionSet(new, pages, tuple(warnings), summary)


def _verify(new: bytes, base: MotionFile, pages: dict[int, WrittenPage], spec, source: str):  # noqa: ANN001, ANN202
    """The new bytes parse to the base's pages but for the written ones, which hold what
    was written (the splitter and the writer checked against the reader)."""
    motion = motion_from_bytes(new, source, spec)  # as read_motion reads
    slots = np.asarray(spec.servo_ids)

    def same(number: int, old, page) -> bool:  # noqa: ANN001
        if number not in pages:
            return page.name == old.name and np.array_equal(page.poses, old.poses)
        want = pages[number]
        links = (page.next_page, page.exit_page) == (want.next_page, want.exit_page)
        named = page.name == old.name  # the base's own name line
        return links and named and np.array_equal(page.poses[:, slots], want.ticks)

    pairs = enumerate(zip(base.pages, motion.pages, strict=False), start=1)
    if len(motion.pages) != len(base.pages) or not all(same(n, a, b) for n, (a, b) in pairs):
        raise MotionFileError(f"{source}: the rewritten file does not read back as written")


def write_motion_set(
    base_path: str | os.PathLike[str],
    gaits: GaitSet,
    calibration: Calibration,
    out: str | os.PathLike[str],
    force: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> tuple[Path, MotionSet]:
    """Write ``motion_set`` to ``out`` atomically; never onto the base, a file the set
    was read from (``GaitSet.files``) or another of ``inputs`` (or without ``force``
    onto any existing file)."""
    path = check_output(out, force=force, inputs=[base_path, *gaits.files, *inputs])
    result = motion_set(base_path, gaits, calibration)
    try:
        atomic_write_bytes(path, result.data)
    except OSError as error:
        raise HardwareError(f"{path}: cannot write: {error.strerror or error}") from None
    return path, result
