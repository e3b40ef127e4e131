"""The played motion of a motion file's pages, as keyframes or as a gait (``import``).

Played motion: pages A..B in file order, each page ``repeat count`` times (its
``play_param`` next/exit links are not followed: the range is the loop). Each step
moves from the previous pose to its own in ``play time / speed rate`` seconds and then
holds it for ``pause / speed rate`` seconds; the motion is a loop, so the first step
moves from the last step's pose. Time 0 is the arrival at the first step's pose, the
gait's period is the loop's duration. Between poses the target is interpolated
linearly or with a cosine ease (``smooth``); the Robotis engine's own acceleration
profile ("ctrl inertial force") is not modelled.

Compliance: each page's ``compliance`` level L of an enabled servo becomes the gait's
compliance slope 2**L ticks (fact sheet section 7 [E]: 5 -> 32, the AX-12 default) for
that ID. A level outside 1..7 (slopes 2..128, the AX-12's seven steps) on a played page
is refused, not clamped: the file then asks for something no AX-12 does. When the
played pages disagree on an ID (the Robotis walk: 6 on the ankles on its start and stop
pages, 5 on its loop pages), the ID gets the level in force for the longest time of the
loop (play and pause times after the speed rate, repeats included; a tie goes to the
level of the earlier page), and motion_to_gait reports that in one line.
"""

import math
from collections.abc import Callable

import numpy as np

from evogait.gait import MatrixGait
from evogait.motionfile.errors import MotionFileError
from evogait.motionfile.format import (
    COMPLIANCE_LEVELS,
    INTERPOLATIONS,
    MAX_KEYFRAMES,
    MAX_LOOP_S,
    MAX_TIMESTAMPS,
    TICK_S,
    MotionFile,
    slot_ids,
)
from evogait.transfer.calibration import Calibration
from evogait.units import rad_to_ticks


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
    slots = slot_ids(spec)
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
