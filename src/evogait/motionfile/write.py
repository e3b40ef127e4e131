"""Writing a gait as a RoboPlus Motion (.mtn) file (``export --format mtn``).

Export writes the gait's timestamps (a matrix gait's own, else ``num_steps`` samples)
as steps of equal play time, 7 per page, pages chained by their next-page links into a
loop. Play times are rounded up to 8 ms and the page's speed rate (3 decimals) makes up
the difference, so the loop keeps the gait's period. Every page's compliance level of
an ID is log2 of the gait's slope for it, 5 (slope 32) for IDs without one. Every goal
passes ``check_commands`` (``evogait.transfer.playback``).
"""

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evogait.atomic import write_text_atomic
from evogait.gait import Gait, MatrixGait
from evogait.motionfile.errors import MotionFileError
from evogait.motionfile.format import (
    BOM,
    COMPLIANCE_LEVELS,
    DEFAULT_COMPLIANCE,
    DEFAULT_EXPORT_STEPS,
    DEFAULT_INERTIAL_FORCE,
    MAX_PAGES,
    MAX_STEP_S,
    NUM_SLOTS,
    SPEED_RATE_MAX,
    SPEED_RATE_MIN,
    STEPS_PER_PAGE,
    TICK_S,
    enable_flags,
    slot_ids,
)
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import (
    check_commands,
    check_period,
    keyframe_speed_shortfall,
)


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
    slots = slot_ids(spec)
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
        "enable=" + " ".join(enable_flags(spec)),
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
