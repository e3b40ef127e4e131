"""Command ``identify``: fit the simulator to recordings of the robot."""

from __future__ import annotations

import click

from evogait.cli.common import COUNT, SEED, Number
from evogait.errors import InputError


def fit_table(fit) -> str:  # noqa: ANN001 -- an identify.Fit (imported lazily)
    """The fit as a table: parameter, nominal, fitted, spread over restarts; the errors."""
    rows = [f"{'parameter':<18}{'nominal':>12}{'fitted':>12}  spread over restarts"]
    for label, nom, val, lo, hi in zip(
        fit.labels, fit.nominal, fit.fitted, fit.spread_min, fit.spread_max, strict=True
    ):
        rows.append(f"{label:<18}{nom:>12.5g}{val:>12.5g}  {lo:.5g} .. {hi:.5g}")
    rows.append(f"error before (nominal): {fit.error_before:.3f} ticks RMS")
    rows.append(f"error after (fitted):   {fit.error_after:.3f} ticks RMS")
    restarts = ", ".join(f"{e:.3f}" for e in fit.restart_errors)
    rows.append(f"restart bests ({fit.method}): {restarts} ticks ({fit.evaluations} evaluations)")
    return "\n".join(rows)


@click.command()
@click.argument("recordings", nargs=-1, required=True, metavar="REC...")
@click.option(
    "--params",
    default="kp,damping,latency,torso_com",
    show_default=True,
    help="Parameters to fit, comma-separated: kp, damping, latency, armature, friction, "
    "backlash, torso_com, floor_friction (boxes: evogait.identify.space).",
)
@click.option("--out", required=True, help="Robot file (TOML) to write the fit to.")
@click.option(
    "--force", is_flag=True, help="Replace an existing --out (never a recording or a run's file)."
)
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the restarts.")
@click.option(
    "--restarts", type=Number(int, 1, 100), default=3, show_default=True, help="CMA-ES runs."
)
@click.option(
    "--max-evals",
    type=COUNT,
    default=None,
    help="Evaluations per restart (default 300); with --per-servo, of each servo's global "
    "search (default 64).",
)
@click.option(
    "--iterations",
    type=COUNT,
    default=None,
    help="With --per-servo: Levenberg-Marquardt iterations of every refinement (default "
    "12 per servo, 8 for the joint fit); fewer is faster and less exact.",
)
@click.option(
    "--per-servo",
    is_flag=True,
    help="Fit every servo on its own from `evogait calibrate` recordings (REC: the "
    "calibrate folder or its servo_*.json files): dead time, stiffness, dead band, punch "
    "and zero per servo, damping, strength and friction shared; with uncertainties.",
)
def identify(
    recordings: tuple[str, ...],
    params: str,
    out: str,
    force: bool,
    seed: int,
    restarts: int,
    max_evals: int | None,
    iterations: int | None,
    per_servo: bool,
) -> None:
    """Fit servo and body parameters to recordings (REC: `evogait record` files).

    Step recordings play on the stand, gait recordings on the floor; the error is the
    RMS in ticks between the simulated and the recorded positions. Writes the fit as a
    robot file (`--robot ROBOT.toml`), atomically; an existing one only with --force.
    One parameter of one coordinate (e.g. `--params latency`) is fitted by a bounded 1-D
    search instead of CMA-ES. A replay simulates at most an hour.
    """
    from evogait.cli.progress import identify_progress
    from evogait.identify.fit import identify as run_identify
    from evogait.identify.replay import segments
    from evogait.identify.robotfile import robot_file_of
    from evogait.identify.space import parse_params
    from evogait.outputs import check_output
    from evogait.recording import RecordingError, load_recording
    from evogait.robot.file import (
        MAX_ROBOT_FILE_BYTES,
        MAX_TEXT_CHARS,
        RobotFileError,
        dumps_robot_file,
        parse_robot_file,
        save_robot_file,
    )

    if per_servo:
        from evogait.cli.identify_servos import identify_servos

        identify_servos(
            recordings, out, force, seed, 64 if max_evals is None else max_evals, iterations
        )
        return
    if iterations is not None:
        raise InputError("`--iterations` is for `--per-servo` fits only")
    max_evals = 300 if max_evals is None else max_evals
    check_output(out, force=force, inputs=recordings)  # before any work
    names = parse_params(params)
    if restarts < 1 or max_evals < 1:
        raise InputError("`restarts` and `max_evals` must be >= 1")
    recs = [load_recording(path) for path in recordings]
    for path, rec in zip(recordings, recs, strict=True):
        try:
            segments(rec)  # a recording replay refuses, named before any fit
        except RecordingError as exc:
            raise RecordingError(f"{path}: {exc}") from None
    masses = sorted({r.mass_kg for r in recs if r.mass_kg is not None})
    flags = f"--params {','.join(names)} --seed {seed} --restarts {restarts}"
    flags += f" --max-evals {max_evals}"
    command = f"evogait identify {' '.join(recordings)} {flags}"
    if len(command) > MAX_TEXT_CHARS:  # the files are listed under 'recordings' anyway
        command = f"evogait identify <the {len(recordings)} recordings> {flags}"
    made_by = {
        "command": command,
        "recordings": list(recordings),
        **({"recorded_mass_kg": masses} if masses else {}),
    }
    # The provenance must fit a robot file before minutes of fitting, not after them.
    room = MAX_ROBOT_FILE_BYTES - 64 * 1024  # the fitted values and their spread
    try:
        size = len(dumps_robot_file(parse_robot_file({"robot": recs[0].robot, "made_by": made_by})))
    except RobotFileError:
        size = MAX_ROBOT_FILE_BYTES + 1
    if size > room:
        raise InputError(
            f"{len(recordings)} recordings are too many to name in one robot file; "
            "fit fewer at a time"
        )
    with identify_progress(max_evals) as progress_fn:
        fit = run_identify(
            recs, names, seed=seed, restarts=restarts, max_evals=max_evals, progress_fn=progress_fn
        )
    click.echo(fit_table(fit))
    click.echo(f"wrote {save_robot_file(robot_file_of(fit, made_by), out)}")


COMMANDS = (identify,)
