"""Commands ``play``, ``record`` and ``pose``: the live robot over its bus.

``play`` plays a gait, ``record`` plays one (or a step test) and reads the servos back
between goal rows, ``pose`` reads the present pose (and may save it as a calibration).
Outputs are written atomically and never overwritten without --force. ``play`` uses the
gait's robot, ``pose`` takes ``--robot``; a calibration file of another robot is refused.
"""

from __future__ import annotations

import json

import click
import numpy as np

from evogait.cli.common import (
    Number,
    RobotChoice,
    cycles_option,
    robot_option,
    warn,
)
from evogait.cli.robot_options import (
    baud_option,
    calibration_option,
    clamp_option,
    force_option,
    gait_plan,
    latency_option,
    port_option,
    speed_option,
    step_ms_or_default,
    step_option,
)
from evogait.errors import InputError
from evogait.robot import ROBOTS


@click.command("play")
@click.argument("gait_spec", metavar="GAIT")
@port_option
@baud_option
@latency_option
@cycles_option(1, "Gait cycles to play; 0 = until Ctrl-C.")
@speed_option
@click.option(
    "--hold",
    is_flag=True,
    help="Keep torque on at the end (it goes off on errors and Ctrl-C anyway).",
)
@calibration_option
@clamp_option
@step_option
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
    from evogait.live.bus import Bus
    from evogait.live.play import play_gait
    from evogait.live.stop import StopOnSignal

    plan = gait_plan(gait_spec, cycles, calibration_path, speed, step_ms, clamp)

    def log(line: str) -> None:
        click.echo(f"evogait: {line}", err=True)

    with StopOnSignal() as stop, Bus(port, baud, latency_ms, plan.robot) as bus:
        report = play_gait(bus, plan, cycles=cycles, hold=hold, stop=stop, log_fn=log)
    click.echo(
        f"played {report.cycles_done} cycle(s), {report.steps_sent} steps; "
        f"latest step {report.max_late_ms:.1f} ms late"
    )


@click.command("pose")
@port_option
@baud_option
@latency_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@calibration_option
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
    from evogait.live.errors import ServoError
    from evogait.outputs import check_output
    from evogait.transfer.calibration import (
        calibration_from_reference_pose,
        load_calibration,
        reference_pose_warnings,
    )
    from evogait.transfer.calibration import save_calibration as save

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
@port_option
@click.option(
    "--out", required=True, type=click.Path(dir_okay=False), help="Recording to write (JSON)."
)
@baud_option
@latency_option
@cycles_option(1, "Gait cycles to play and record; 0 = until Ctrl-C.")
@calibration_option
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
@speed_option
@clamp_option
@step_option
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
@force_option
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
    from evogait.outputs import check_output
    from evogait.recording import save_recording
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.errors import HardwareError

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
        plan = gait_plan(gait_spec, cycles, calibration_path, speed, step_ms, clamp)
        sampled, kind, row_slopes = _sample_ids(sample, plan, plan.robot), "gait", None
        settings.update(
            gait=gait_spec, cycles=cycles, speed=plan.speed, step_ms=step_ms_or_default(step_ms)
        )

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


COMMANDS = (play, record, pose)
