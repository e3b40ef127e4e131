"""Options and helpers shared by the commands that export to or drive the physical robot.

The click options of ``export``, ``import``, ``play``, ``record``, ``pose`` and ``drive``
(calibration, clamp, step, speed, port, baud, latency, force), and the checked playback
table of a gait with its warnings.
"""

from __future__ import annotations

from pathlib import Path

import click

from evogait.cli.common import (
    FLOAT,
    Number,
    warn,
)
from evogait.errors import InputError

calibration_option = click.option(
    "--calibration",
    "calibration_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Calibration file (JSON) of your robot; default: sign +1, fact-sheet offsets and limits.",
)
clamp_option = click.option(
    "--clamp", is_flag=True, help="Clip targets into the joint limits instead of refusing the gait."
)
step_option = click.option(
    "--step-ms",
    type=FLOAT,
    default=None,
    help="Time between two sent poses in ms (default 24).",
)
speed_option = click.option(
    "--speed",
    type=Number(int, 1, 1023),
    default=None,
    help="AX-12 moving speed of the gait, 1..speed cap (default: the calibration's speed_cap).",
)
port_option = click.option(
    "--port", required=True, help="Serial device of the USB2Dynamixel/U2D2, e.g. /dev/ttyUSB0."
)
baud_option = click.option(
    "--baud",
    type=Number(int, 1, 4_500_000),  # the U2D2's fastest rate
    default=1_000_000,
    show_default=True,
    help="Bus baud rate (Bioloid: 1 Mbps).",
)
latency_option = click.option(
    "--latency-ms",
    type=Number(float, 1.0, 255.0),  # the FTDI latency timer's range
    default=16.0,
    show_default=True,
    help="USB latency timer of the adapter; a status packet is awaited 2x this + 2 ms.",
)
force_option = click.option("--force", is_flag=True, help="Overwrite existing output files.")


def gait_name(gait_spec: str) -> str:
    """A gait file's stem, or the built-in gait's name."""
    return Path(gait_spec).stem if Path(gait_spec).suffix else gait_spec


def gait_plan(gait_spec, cycles, calibration_path, speed, step_ms, clamp):  # noqa: ANN001, ANN202
    """The checked plan of GAIT for ``play`` and ``record`` (warnings on stderr)."""
    from evogait.gait import load_gait
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.playback import make_plan, speed_shortfall

    if cycles < 0:
        raise InputError(f"--cycles must be 0 (until Ctrl-C) or more, got {cycles}")
    gait = load_gait(gait_spec)
    calibration = load_calibration(calibration_path, gait.spec)
    plan = make_plan(gait, calibration, speed, step_ms_or_default(step_ms), clamp)
    warn_plan(plan.num_clamped, speed_shortfall(plan))
    return plan


def step_ms_or_default(step_ms: float | None) -> float:
    """``--step-ms`` as given, else the default time between two sent poses."""
    from evogait.transfer.playback import DEFAULT_STEP_MS

    return DEFAULT_STEP_MS if step_ms is None else step_ms


def warn_plan(num_clamped: int, shortfall: str | None) -> None:
    """The warnings of every export and of play: clipped targets, a lagging servo."""
    if num_clamped:
        warn(f"--clamp clipped {num_clamped} target(s) into the limits")
    if shortfall:
        warn(shortfall)
