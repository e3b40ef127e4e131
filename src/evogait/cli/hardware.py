"""Commands ``export``, ``import``, ``play``, ``record`` and ``pose``: the physical robot.

Outputs are written atomically and never overwritten without --force. ``export`` and
``play`` use the gait's robot, ``import`` and ``pose`` take ``--robot``; a calibration
file of another robot is refused.
"""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from evogait.cli.common import (
    FLOAT,
    Number,
    RobotChoice,
    cycles_option,
    robot_option,
    warn,
)
from evogait.cli.run import BalanceType, flag_inputs
from evogait.errors import InputError
from evogait.robot import ROBOTS

_calibration_option = click.option(
    "--calibration",
    "calibration_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Calibration file (JSON) of your robot; default: sign +1, fact-sheet offsets and limits.",
)
_clamp_option = click.option(
    "--clamp", is_flag=True, help="Clip targets into the joint limits instead of refusing the gait."
)
_step_option = click.option(
    "--step-ms",
    type=FLOAT,
    default=None,
    help="Time between two sent poses in ms (default 24).",
)
_speed_option = click.option(
    "--speed",
    type=Number(int, 1, 1023),
    default=None,
    help="AX-12 moving speed of the gait, 1..speed cap (default: the calibration's speed_cap).",
)
_port_option = click.option(
    "--port", required=True, help="Serial device of the USB2Dynamixel/U2D2, e.g. /dev/ttyUSB0."
)
_baud_option = click.option(
    "--baud",
    type=Number(int, 1, 4_500_000),  # the U2D2's fastest rate
    default=1_000_000,
    show_default=True,
    help="Bus baud rate (Bioloid: 1 Mbps).",
)
_latency_option = click.option(
    "--latency-ms",
    type=Number(float, 1.0, 255.0),  # the FTDI latency timer's range
    default=16.0,
    show_default=True,
    help="USB latency timer of the adapter; a status packet is awaited 2x this + 2 ms.",
)
_force_option = click.option("--force", is_flag=True, help="Overwrite existing output files.")


def _gait_name(gait_spec: str) -> str:
    """A gait file's stem, or the built-in gait's name."""
    return Path(gait_spec).stem if Path(gait_spec).suffix else gait_spec


def _gait_plan(gait_spec, cycles, calibration_path, speed, step_ms, clamp):  # noqa: ANN001, ANN202
    """The checked plan of GAIT for ``play`` and ``record`` (warnings on stderr)."""
    from evogait.gait import load_gait
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.playback import make_plan, speed_shortfall

    if cycles < 0:
        raise InputError(f"--cycles must be 0 (until Ctrl-C) or more, got {cycles}")
    gait = load_gait(gait_spec)
    calibration = load_calibration(calibration_path, gait.spec)
    plan = make_plan(gait, calibration, speed, _step_ms(step_ms), clamp)
    _warn(plan.num_clamped, speed_shortfall(plan))
    return plan


def _step_ms(step_ms: float | None) -> float:
    from evogait.transfer.playback import DEFAULT_STEP_MS

    return DEFAULT_STEP_MS if step_ms is None else step_ms


def _warn(num_clamped: int, shortfall: str | None) -> None:
    """The warnings of every export and of play: clipped targets, a lagging servo."""
    if num_clamped:
        warn(f"--clamp clipped {num_clamped} target(s) into the limits")
    if shortfall:
        warn(shortfall)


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
@_calibration_option
@_clamp_option
@_speed_option
@_step_option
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
@_force_option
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
    from evogait.gait import load_gait
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.errors import check_output, write_text_atomic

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
        from evogait.motionfile.read import motion_export

        _no_balance(balance, fmt)
        if speed is not None or step_ms is not None:
            raise InputError("--speed and --step-ms apply to cm530-c only (use --steps for mtn)")
        name = _gait_name(gait_spec)
        motion = motion_export(gait, calibration, steps, first_page, name[:32], clamp)
        _warn(motion.num_clamped, motion.speed_warning)
        path = write_text_atomic(out, motion.text, force=force, inputs=inputs)
        click.echo(f"wrote {path}")
        return
    from evogait.cm530.gait_program import write_cm530_project
    from evogait.transfer.playback import make_plan, speed_shortfall

    if steps is not None or first_page != 1:
        raise InputError("--steps and --first-page apply to mtn only")
    plan = make_plan(gait, calibration, speed, _step_ms(step_ms), clamp)
    balance = _gait_balance(balance, gait_spec)
    _warn(plan.num_clamped, speed_shortfall(plan))
    _balance_step_warning(balance, step_ms)
    folder = write_cm530_project(
        plan, out, gait_name=_gait_name(gait_spec), force=force, balance=balance, inputs=inputs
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
    from evogait.steer import load_set
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.errors import check_output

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
@_calibration_option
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
    from evogait.motionfile.read import motion_to_gait, parse_page_range, read_motion
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.errors import HardwareError, check_output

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


@click.command("play")
@click.argument("gait_spec", metavar="GAIT")
@_port_option
@_baud_option
@_latency_option
@cycles_option(1, "Gait cycles to play; 0 = until Ctrl-C.")
@_speed_option
@click.option(
    "--hold",
    is_flag=True,
    help="Keep torque on at the end (it goes off on errors and Ctrl-C anyway).",
)
@_calibration_option
@_clamp_option
@_step_option
def play(
    gait_spec: str,
    port: str,
    baud: int,
    latency_ms: float,
    cycles: int,
    speed: int | None,
    hold: bool,
    calibration_path: str | None,
    clamp: bool,
    step_ms: float | None,
) -> None:
    """Play GAIT on the robot over a USB2Dynamixel/U2D2 (Protocol 1.0)."""
    from evogait.live.bus import Bus, play_gait
    from evogait.live.stop import StopOnSignal

    plan = _gait_plan(gait_spec, cycles, calibration_path, speed, step_ms, clamp)

    def log(line: str) -> None:
        click.echo(f"evogait: {line}", err=True)

    with StopOnSignal() as stop, Bus(port, baud, latency_ms, plan.robot) as bus:
        report = play_gait(bus, plan, cycles=cycles, hold=hold, stop=stop, log_fn=log)
    click.echo(
        f"played {report.cycles_done} cycle(s), {report.steps_sent} steps; "
        f"latest step {report.max_late_ms:.1f} ms late"
    )


@click.command("pose")
@_port_option
@_baud_option
@_latency_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_calibration_option
@click.option(
    "--save-calibration",
    type=click.Path(dir_okay=False),
    default=None,
    help="With the robot held in the reference pose, write a calibration file whose "
    "offsets are the present positions.",
)
@click.option("--force", is_flag=True, help="Overwrite an existing --save-calibration file.")
@robot_option
def pose(
    port: str,
    baud: int,
    latency_ms: float,
    as_json: bool,
    calibration_path: str | None,
    save_calibration: str | None,
    force: bool,
    robot: RobotChoice,
) -> None:
    """Read and print every servo's present position (address 36); torque is left as it is."""
    from evogait.live.bus import Bus, read_pose
    from evogait.transfer.calibration import (
        calibration_from_reference_pose,
        load_calibration,
        reference_pose_warnings,
    )
    from evogait.transfer.calibration import save_calibration as save
    from evogait.transfer.errors import ServoError, check_output

    spec = ROBOTS[robot.name]  # a robot file: its base robot's servos
    calibration = load_calibration(calibration_path, spec, "--robot")
    if save_calibration:
        # before talking to the robot; never onto the --calibration it reads
        check_output(save_calibration, force=force, inputs=[p for p in (calibration_path,) if p])
    with Bus(port, baud, latency_ms, spec) as bus:
        ticks, silent = read_pose(bus)
    angles = calibration.to_rad(np.where(ticks < 0, np.asarray(calibration.offset), ticks))
    if as_json:
        servos = {
            str(sid): {
                "name": spec.joint_names[i],
                "ticks": None if ticks[i] < 0 else int(ticks[i]),
                "angle_rad": None if ticks[i] < 0 else round(float(angles[i]), 6),
                "angle_deg": None if ticks[i] < 0 else round(float(np.rad2deg(angles[i])), 3),
            }
            for i, sid in enumerate(spec.servo_ids)
        }
        document = {
            "port": port,
            "ticks": [None if t < 0 else int(t) for t in ticks],
            "servos": servos,
        }
        click.echo(json.dumps(document))
    else:
        click.echo(f"{'ID':>3} {'joint':<17} {'ticks':>5} {'angle':>8}")
        for i, (sid, name) in enumerate(zip(spec.servo_ids, spec.joint_names, strict=True)):
            if ticks[i] < 0:
                click.echo(f"{sid:>3} {name:<17} {'--':>5} {'--':>8}")
            else:
                click.echo(f"{sid:>3} {name:<17} {ticks[i]:>5} {np.rad2deg(angles[i]):>7.1f}°")
    if silent:
        raise ServoError(
            f"servo(s) {', '.join(map(str, silent))} do not answer on {port} at {baud} bps"
        )
    if save_calibration:
        for warning in reference_pose_warnings(ticks, calibration):
            warn(warning)
        new = calibration_from_reference_pose(ticks, calibration, source=save_calibration)
        path = save(new, save_calibration, force=force)
        click.echo(f"wrote {path}", err=True)


def _sample_ids(sample: str, plan, spec) -> tuple[int, ...]:  # noqa: ANN001
    """--sample: 'moving' (the servos the gait moves) or a comma-separated ID list."""
    from evogait.live.recorder import moving_ids

    if sample.strip().lower() == "moving":
        return moving_ids(plan)
    try:
        ids = tuple(int(part) for part in sample.split(","))
    except ValueError:
        raise InputError(f"--sample must be 'moving' or IDs like 9,11,13, got {sample!r}") from None
    if len(set(ids)) != len(ids) or not set(ids) <= set(spec.servo_ids):
        raise InputError(f"--sample: IDs must be distinct servos of {spec.name} ({spec.id_text})")
    return ids


@click.command("record")
@click.argument("gait_spec", metavar="[GAIT]", required=False)
@_port_option
@click.option(
    "--out", required=True, type=click.Path(dir_okay=False), help="Recording to write (JSON)."
)
@_baud_option
@_latency_option
@cycles_option(1, "Gait cycles to play and record; 0 = until Ctrl-C.")
@_calibration_option
@click.option(
    "--mass",
    "mass_kg",
    type=Number(float, 0.1, 10.0),
    default=None,
    help="The robot's weighed mass in kg, stored with the recording.",
)
@click.option(
    "--sample",
    default="moving",
    show_default=True,
    help="Servos to read: 'moving' (those the gait moves) or IDs like 9,11,13.",
)
@_speed_option
@_clamp_option
@_step_option
@click.option(
    "--test",
    type=click.Choice(["step"]),
    default=None,
    help="step: on a stand, step one joint at compliance slopes 16, 32, 64 (no GAIT).",
)
@click.option(
    "--joint", type=Number(int, 0, 253), default=None, help="step test: servo ID to step."
)
@click.option(
    "--amplitude",
    type=Number(int, 1, 50),
    default=None,
    help="step test: step size in ticks, 1..50 (default 10).",
)
@click.option(
    "--steps",
    type=Number(int, 1, 100),
    default=None,
    help="step test: steps each way per slope (default 3).",
)
@click.option(
    "--hold-ms",
    type=Number(int, 100, 5000),
    default=None,
    help="step test: how long each step is held, in ms (default 400).",
)
@robot_option
@_force_option
def record(
    gait_spec: str | None,
    port: str,
    out: str,
    baud: int,
    latency_ms: float,
    cycles: int,
    calibration_path: str | None,
    mass_kg: float | None,
    sample: str,
    speed: int | None,
    clamp: bool,
    step_ms: float | None,
    test: str | None,
    joint: int | None,
    amplitude: int | None,
    steps: int | None,
    hold_ms: int | None,
    robot: RobotChoice,
    force: bool,
) -> None:
    """Play GAIT (as ``play`` does, every safety rule included) and record the servos;
    or, with ``--test step``, record a step test of one joint.

    Between goal rows, the sampled servos are read round-robin with one READ of
    addresses 36..42 each (position, speed, load, voltage), only when a read fits
    before the next row is due: the gait keeps play's schedule. The recording
    (evogait.recording) is written atomically at the end, and also, with
    what was recorded so far, after Ctrl-C (exit 130) or an error (exit 2), once torque
    is off. Full-sample rates measured on an emulated 1 Mbps bus (pseudo-terminal,
    24 ms rows): 18 servos 190-230/s, 12 servos 260-490/s, 1 servo 2,900-4,600/s; on a
    real USB2Dynamixel/U2D2 expect 1-2 ms per read at best (latency timer 1 ms, return
    delay 500 us), i.e. some 40-80 full samples/s for 12 servos.
    """
    from evogait.live.bus import Bus
    from evogait.live.recorder import Recorder, step_test_plan
    from evogait.live.recorder import record as record_plan
    from evogait.live.stop import StopOnSignal
    from evogait.recording import save_recording
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.errors import HardwareError, check_output

    inputs = [p for p in (gait_spec, calibration_path) if p]
    check_output(out, force=force, inputs=inputs)  # before any work
    step_only = {"--joint": joint, "--amplitude": amplitude, "--steps": steps, "--hold-ms": hold_ms}
    settings: dict[str, object] = {"port": port, "baud": baud, "latency_ms": latency_ms}
    if test == "step":
        if gait_spec is not None:
            raise InputError("--test step plays no gait: leave GAIT out")
        if joint is None:
            raise InputError("--test step needs --joint ID")
        spec = ROBOTS[robot.name]  # a robot file: its base robot's servos
        calibration = load_calibration(calibration_path, spec, "--robot")
        amplitude = 10 if amplitude is None else amplitude
        steps = 3 if steps is None else steps
        hold_ms = 400 if hold_ms is None else hold_ms
        plan, row_slopes = step_test_plan(calibration, joint, amplitude, steps, hold_ms)
        sampled, kind, cycles = (joint,), "step", 1
        settings["test"] = {
            "name": "step", "joint": joint, "amplitude_ticks": amplitude, "steps": steps,
            "hold_ms": hold_ms, "slopes": sorted(set(row_slopes)),
        }  # fmt: skip
    else:
        if gait_spec is None:
            raise InputError("give a GAIT to record, or --test step --joint ID")
        given = [name for name, value in step_only.items() if value is not None]
        if given:
            raise InputError(f"{given[0]} applies to --test step only")
        plan = _gait_plan(gait_spec, cycles, calibration_path, speed, step_ms, clamp)
        sampled, kind, row_slopes = _sample_ids(sample, plan, plan.robot), "gait", None
        settings.update(gait=gait_spec, cycles=cycles, speed=plan.speed, step_ms=_step_ms(step_ms))

    def log(line: str) -> None:
        click.echo(f"evogait: {line}", err=True)

    written: list[str] = []  # what save wrote, if anything

    def save(recorder: Recorder) -> str:
        recording = recorder.recording(plan, kind, mass_kg, settings)
        if recording is None:
            return "nothing recorded yet: no recording written"
        settings["sample_rate_hz"] = round(recording.sample_rate_hz, 2)
        recording = recorder.recording(plan, kind, mass_kg, settings)
        try:
            path = check_output(out, force=force, inputs=inputs)
            save_recording(recording, path)  # type: ignore[arg-type]
        except OSError as error:
            raise HardwareError(f"{out}: cannot write the recording: {error}") from None
        written.append(str(path))
        return (
            f"recording of {recording.sample_t_s.shape[0]} samples "  # type: ignore[union-attr]
            f"({recording.sample_rate_hz:.1f}/s) written to {out}"  # type: ignore[union-attr]
        )

    with StopOnSignal() as stop, Bus(port, baud, latency_ms, plan.robot) as bus:
        recorder = Recorder(bus, sampled, row_slopes, joint if test == "step" else None)
        log(f"recording servo(s) {', '.join(map(str, sampled))}")
        report = record_plan(bus, plan, recorder, save, cycles=cycles, stop=stop, log_fn=log)
    num = len(recorder.rows)
    if not written:  # the gait played, but no read fitted between its rows
        raise HardwareError(
            f"no full sample of servo(s) {', '.join(map(str, sampled))} fitted between the "
            f"{len(recorder.goal_t)} goal rows: no recording written (sample fewer servos, "
            "or a longer --step-ms)"
        )
    click.echo(
        f"recorded {len(recorder.goal_t)} goal rows and {num} samples of "
        f"{len(sampled)} servo(s); latest step {report.max_late_ms:.1f} ms late; wrote {out}"
    )


COMMANDS = (export, import_motion, play, record, pose)
