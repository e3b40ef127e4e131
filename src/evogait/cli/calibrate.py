"""Command ``calibrate``: the servo test of every joint, the robot hung on a stand.

Thin: parses the options, checks everything before the port opens
(``live.calibrate.prepare``), runs the joints (``live.calibrate.run_calibration``) and
shows the progress: a rich bar on a terminal, one plain line per joint elsewhere.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

import click

from evogait.cli.common import RobotChoice, robot_option
from evogait.cli.progress import Bars
from evogait.cli.robot_options import (
    baud_option,
    calibration_option,
    latency_option,
    port_option,
)
from evogait.errors import InputError
from evogait.robot import ROBOTS

if TYPE_CHECKING:
    from rich.console import Console

    from evogait.live.calibrate import CalibrateProgress


def _echo(line: str) -> None:
    click.echo(f"evogait calibrate: {line}", err=True)


def _left(seconds: float) -> str:
    s = max(0, round(seconds))
    return f"{s // 60}:{s % 60:02d}"


@contextmanager
def calibrate_progress(
    console: Console | None = None,
) -> Iterator[Callable[[CalibrateProgress], None]]:
    """``run_calibration``'s ``progress_fn``: a bar over the joints (joint k of n, its
    servo and name, time left); off a terminal a line per joint started, done, skipped."""
    finished = [0]  # joints done or skipped: the bar's whole part
    with Bars(console) as bars:

        def show(p: CalibrateProgress) -> None:
            what = f"joint {p.index} of {p.num_joints}: servo {p.servo_id} ({p.name})"
            if p.state != "testing":
                finished[0] += 1
            if bars.live:
                bars.show(
                    "calibrate",
                    f"joint {p.index} of {p.num_joints}",
                    finished[0] + (p.fraction if p.state == "testing" else 0.0),
                    p.num_joints,
                    f"servo {p.servo_id} {p.name}",
                    p.seconds_left,
                )
            elif p.state == "skipped":
                _echo(f"{what} already recorded, skipped")
            elif p.state == "done":
                _echo(f"{what} done, {p.samples} samples; {_left(p.seconds_left)} left")
            elif p.fraction == 0.0:
                _echo(f"{what} testing; {_left(p.seconds_left)} left")

        yield show


def _slopes(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(","))
    except ValueError:
        raise InputError(
            f"`slopes` must be compliance slopes like 32 or 16,32,64, got {text!r:.40}"
        ) from None


@click.command("calibrate")
@port_option
@click.option(
    "--out",
    required=True,
    type=click.Path(file_okay=False),
    help="Folder for the recordings (servo_<ID>.json) and calibrate.json; rerun on it to "
    "go on after a stop.",
)
@calibration_option
@click.option(
    "--joints",
    default=None,
    help="Servos to test, in order, e.g. 1-18 or 9,11,13 (default: every servo).",
)
@click.option(
    "--slopes",
    default="32",
    show_default=True,
    help="Compliance slopes to test each joint at, e.g. 16,32,64 (about 6 s each).",
)
@baud_option
@latency_option
@robot_option
def calibrate(
    port: str,
    out: str,
    calibration_path: str | None,
    joints: str | None,
    slopes: str,
    baud: int,
    latency_ms: float,
    robot: RobotChoice,
) -> None:
    """Measure every servo of the robot hung on a stand, feet off the ground.

    For each joint in turn, every other servo holding the ready pose, the joint plays
    the servo test (steps, small steps and a chirp at each slope, about 6 s a slope)
    and only that servo is read back; every rule of ``play`` applies (pings, limit
    registers, slow ramp, limits and speed cap, health check). Torque stays on between
    joints and goes off at the end, on Ctrl-C and on any error. Each joint's recording
    is written once its test finished; rerun the same command to go on after a stop.
    """
    from evogait.live.bus import Bus
    from evogait.live.calibrate import parse_joints, prepare, run_calibration
    from evogait.live.stop import StopOnSignal
    from evogait.transfer.calibration import load_calibration

    spec = ROBOTS[robot.name]  # a robot file: its base robot's servos
    calibration = load_calibration(calibration_path, spec, "--robot")
    ids = parse_joints(joints, spec) if joints is not None else spec.servo_ids
    settings = {"port": port, "baud": baud, "latency_ms": latency_ms}
    job = prepare(out, calibration, ids, _slopes(slopes), calibration_path, settings)
    if not job.todo:
        click.echo(f"all {len(job.joints)} joints already recorded in {out}; nothing to do")
        return

    def log(line: str) -> None:
        click.echo(f"evogait: {line}", err=True)

    with (
        calibrate_progress() as show,
        StopOnSignal() as stop,
        Bus(port, baud, latency_ms, calibration.spec) as bus,
    ):
        report = run_calibration(bus, job, stop=stop, log_fn=log, progress_fn=show)
    skipped = f", {len(report.skipped)} skipped (recorded before)" if report.skipped else ""
    click.echo(
        f"recorded {len(report.recorded)} of {len(job.joints)} joints{skipped} in {out}; "
        "torque is off on all servos"
    )


COMMANDS = (calibrate,)
