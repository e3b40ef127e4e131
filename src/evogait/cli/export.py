"""Commands ``export`` and ``import``: a gait to and from the robot's files.

``export`` writes a RoboPlus Motion (.mtn) file or a CM-530 C program (of a gait or of a
steering set); ``import`` reads .mtn pages back as a gait. Outputs are written
atomically and never overwritten without --force. ``export`` uses the gait's robot,
``import`` takes ``--robot``; a calibration file of another robot is refused.
"""

from __future__ import annotations

from pathlib import Path

import click

from evogait.cli.common import (
    FLOAT,
    Number,
    RobotChoice,
    robot_option,
    warn,
)
from evogait.cli.robot_options import (
    calibration_option,
    clamp_option,
    force_option,
    gait_name,
    speed_option,
    step_ms_or_default,
    step_option,
    warn_plan,
)
from evogait.cli.run import BalanceType, flag_inputs
from evogait.errors import InputError
from evogait.robot import ROBOTS


@click.command("export")
@click.argument("gait_spec", metavar="[GAIT]", required=False)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["cm530-c", "mtn", "mtn-set"]),
    required=True,
    help="cm530-c: C program + Makefile for the CM-530; mtn: RoboPlus Motion file; mtn-set: "
    "a steering set in the walking pages 32-103 of your stock motion file (--base).",
)
@click.option(
    "--out", "out", required=True, type=click.Path(), help="Output folder (cm530-c) or .mtn file."
)
@click.option(
    "--set",
    "set_spec",
    metavar="SPEC",
    default=None,
    help="A steering set instead of GAIT (mtn-set, cm530-c): builtin, stock:FILE.mtn or a set "
    "TOML; mtn-set default: builtin.",
)
@click.option(
    "--base",
    "base_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="mtn-set: your robot's stock Type A motion file; every page but 32-103 is kept as is.",
)
@calibration_option
@clamp_option
@speed_option
@step_option
@click.option(
    "--steps",
    type=Number(int, 1, 4096),
    default=None,
    help="mtn: keyframes per cycle of a non-matrix gait (default 32).",
)
@click.option(
    "--first-page",
    type=Number(int, 1, 255),
    default=1,
    show_default=True,
    help="mtn: page number of the gait's first page.",
)
@click.option(
    "--balance",
    type=BalanceType(),
    is_flag=False,
    flag_value="on",
    default=None,
    help="cm530-c: the gyro balance law in the program (a GS-12 on ports 3 and 4 of the "
    "CM-530, read each row; the same integers as simulate --balance): --balance or 'on' "
    "(the gait file's meta.balance gains, else the defaults), 'off', four gains "
    "KNEE,ANKLE_PITCH,HIP_ROLL,ANKLE_ROLL in ticks per ADC count, NAME=VALUE pairs (the "
    "gains, filter, limit_ticks) or a file with a [balance] table. Default: the gait "
    "file's meta.balance, else off. `play` from a PC cannot read the gyro.",
)
@force_option
def export(
    gait_spec: str | None,
    fmt: str,
    out: str,
    set_spec: str | None,
    base_path: str | None,
    calibration_path: str | None,
    clamp: bool,
    speed: int | None,
    step_ms: float | None,
    steps: int | None,
    first_page: int,
    balance,  # noqa: ANN001 - BalanceType's value
    force: bool,
) -> None:
    """Export GAIT (built-in name or gait file), or a steering set (--set), for the
    physical robot."""
    from evogait.atomic import write_text_atomic
    from evogait.gait import load_gait
    from evogait.outputs import check_output
    from evogait.transfer.calibration import load_calibration

    if fmt != "mtn-set" and base_path is not None:
        raise InputError("--base applies to --format mtn-set only")
    if fmt == "mtn-set" or set_spec is not None:
        _export_set(
            gait_spec, fmt, out, set_spec or "builtin", base_path, calibration_path, clamp,
            speed, step_ms, steps, first_page, _set_balance(balance, fmt), force,
        )  # fmt: skip
        return
    if gait_spec is None:
        raise InputError("give a GAIT to export, or a steering set with --set SPEC")
    inputs = [p for p in (gait_spec, calibration_path, *flag_inputs()) if p]
    check_output(out, force=force, folder=fmt == "cm530-c", inputs=inputs)  # before any work
    gait = load_gait(gait_spec)
    calibration = load_calibration(calibration_path, gait.spec)
    if fmt == "mtn":
        from evogait.motionfile.write import motion_export

        _no_balance(balance, fmt)
        if speed is not None or step_ms is not None:
            raise InputError("--speed and --step-ms apply to cm530-c only (use --steps for mtn)")
        name = gait_name(gait_spec)
        motion = motion_export(gait, calibration, steps, first_page, name[:32], clamp)
        warn_plan(motion.num_clamped, motion.speed_warning)
        path = write_text_atomic(out, motion.text, force=force, inputs=inputs)
        click.echo(f"wrote {path}")
        return
    from evogait.cm530.gait_program import write_cm530_project
    from evogait.transfer.playback import make_plan, speed_shortfall

    if steps is not None or first_page != 1:
        raise InputError("--steps and --first-page apply to mtn only")
    plan = make_plan(gait, calibration, speed, step_ms_or_default(step_ms), clamp)
    balance = _gait_balance(balance, gait_spec)
    warn_plan(plan.num_clamped, speed_shortfall(plan))
    _balance_step_warning(balance, step_ms)
    folder = write_cm530_project(
        plan, out, gait_name=gait_name(gait_spec), force=force, balance=balance, inputs=inputs
    )
    click.echo(
        f"wrote {folder} ({plan.num_steps} steps per {plan.period_s:.3f} s cycle"
        f"{_balance_note(balance)}); see {folder}/README.md"
    )


def _gait_balance(balance, gait_spec: str):  # noqa: ANN001, ANN202 - BalanceType's value
    """GAIT's balance (``balance_for``): the flag's, else a gait file's meta.balance."""
    from evogait.balance.config import BalanceConfig, balance_for

    if balance is None and not Path(gait_spec).is_file():
        return BalanceConfig()  # a built-in gait has no meta.balance
    return balance_for(balance, gait_spec)


def _no_balance(balance, fmt: str) -> None:  # noqa: ANN001 - BalanceType's value
    """Refuse --balance (other than off) for a format without a program to run it."""
    if balance == "on" or getattr(balance, "enabled", False):
        raise InputError(
            f"--balance applies to --format cm530-c only: a {fmt} file plays on the Robotis "
            "firmware, which runs no evogait law"
        )


def _set_balance(balance, fmt: str):  # noqa: ANN001, ANN202 - BalanceType's value
    """A steering set's balance: off unless --balance asks (a set has no meta.balance)."""
    from evogait.balance.config import BalanceConfig

    if fmt != "cm530-c":
        _no_balance(balance, fmt)
        return None
    if balance == "on":
        return BalanceConfig(enabled=True)
    return balance


def _balance_step_warning(balance, step_ms: float | None) -> None:  # noqa: ANN001
    """The law steps once per row: another --step-ms is another control period."""
    from evogait.transfer.playback import DEFAULT_STEP_MS

    if balance is not None and balance.enabled and step_ms not in (None, DEFAULT_STEP_MS):
        warn(
            f"--balance: the law steps once per row, so at --step-ms {step_ms:g} its filter "
            f"and gains act per {step_ms:g} ms, where the simulator's act per "
            f"{DEFAULT_STEP_MS:g} ms"
        )


def _balance_note(balance) -> str:  # noqa: ANN001
    if balance is None or not balance.enabled:
        return ""
    gains = "/".join(f"{g:g}" for g in balance.gains())
    return f"; gyro balance on, gains {gains}, limit {balance.limit_ticks} ticks"


def _export_set(
    gait_spec: str | None,
    fmt: str,
    out: str,
    set_spec: str,
    base_path: str | None,
    calibration_path: str | None,
    clamp: bool,
    speed: int | None,
    step_ms: float | None,
    steps: int | None,
    first_page: int,
    balance,  # noqa: ANN001 - a BalanceConfig or None
    force: bool,
) -> None:
    """``export --set SPEC``: a steering set as an mtn-set file or a cm530-c project."""
    from evogait.outputs import check_output
    from evogait.steer import load_set
    from evogait.transfer.calibration import load_calibration

    if gait_spec is not None:
        raise InputError("give GAIT or a steering set (--set SPEC), not both")
    if fmt == "mtn":
        raise InputError("--format mtn writes one gait; a set goes into --format mtn-set --base")
    if steps is not None or first_page != 1:
        raise InputError("--steps and --first-page apply to mtn only")
    if clamp:
        raise InputError("--clamp does not apply to a steering set: its poses must be in limits")
    if fmt == "mtn-set" and base_path is None:
        raise InputError("--format mtn-set needs --base MY.mtn, your robot's stock motion file")
    if fmt == "mtn-set" and (speed is not None or step_ms is not None):
        raise InputError("--speed and --step-ms apply to cm530-c only")
    spec_file = set_spec[len("stock:") :] if set_spec.startswith("stock:") else set_spec
    inputs = [p for p in (base_path, calibration_path, spec_file) if p and p != "builtin"]
    inputs += flag_inputs()
    check_output(out, force=force, folder=fmt == "cm530-c", inputs=inputs)  # before any work
    gaits = load_set(set_spec)
    inputs += [str(p) for p in gaits.files]  # its stock: base and gait files, read from it
    check_output(out, force=force, folder=fmt == "cm530-c", inputs=inputs)
    calibration = load_calibration(calibration_path, gaits.spec)
    if fmt == "cm530-c":
        from evogait.cm530.steer_program import write_cm530_set_project

        _balance_step_warning(balance, step_ms)
        folder, summary = write_cm530_set_project(
            gaits, calibration, out, speed=speed, step_ms=step_ms, force=force, balance=balance,
            inputs=inputs,
        )  # fmt: skip
        click.echo(f"wrote {folder}: {summary}")
        return
    from evogait.motionfile.dropin import write_motion_set

    path, result = write_motion_set(base_path, gaits, calibration, out, force=force, inputs=inputs)
    for line in result.warnings:
        warn(line)
    click.echo(f"wrote {path}: {result.summary}")


@click.command("import")
@click.argument("motion_path", metavar="FILE.mtn", type=click.Path(dir_okay=False))
@click.option("--pages", required=True, help="Page range A-B (1-based, inclusive), e.g. 36-39.")
@click.option(
    "--out", required=True, type=click.Path(dir_okay=False), help="Gait file to write (JSON)."
)
@calibration_option
@click.option(
    "--interpolation",
    type=click.Choice(["linear", "smooth"]),
    default="linear",
    show_default=True,
    help="How targets move between steps.",
)
@click.option(
    "--step-ms",
    type=FLOAT,
    default=None,
    help="Time grid of the gait in ms (default: the keyframes if evenly spaced, else 8).",
)
@click.option("--force", is_flag=True, help="Overwrite an existing gait file.")
@robot_option
def import_motion(
    motion_path: str,
    pages: str,
    out: str,
    calibration_path: str | None,
    interpolation: str,
    step_ms: float | None,
    force: bool,
    robot: RobotChoice,
) -> None:
    """Turn pages of a RoboPlus Motion file into a gait file."""
    from evogait.gait import save_gait
    from evogait.motionfile.read import read_motion
    from evogait.motionfile.to_gait import motion_to_gait, parse_page_range
    from evogait.outputs import check_output
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.errors import HardwareError

    inputs = [p for p in (motion_path, calibration_path) if p]
    check_output(out, force=force, inputs=inputs)  # before any work
    spec = ROBOTS[robot.name]  # a robot file: its base robot's servos
    motion = read_motion(motion_path, spec)
    first, last = parse_page_range(pages, len(motion.pages))
    calibration = load_calibration(calibration_path, spec, "--robot")
    gait = motion_to_gait(motion, first, last, calibration, step_ms, interpolation, warn)
    check_output(out, force=force, inputs=inputs)
    names = "+".join(p.name for p in motion.pages[first - 1 : last] if p.name)
    meta = {"source": str(motion_path), "pages": f"{first}-{last}", "interpolation": interpolation}
    try:
        save_gait(gait, out, name=names[:200] or None, meta=meta)
    except OSError as error:  # full disk, read-only folder: save_gait leaves no partial file
        raise HardwareError(f"{out}: cannot write: {error.strerror or error}") from None
    click.echo(
        f"wrote {out}: {gait.num_timestamps} timestamps, {gait.period_s:.3f} s, "
        f"motors {', '.join(map(str, gait.motor_ids))}"
    )


COMMANDS = (export, import_motion)
