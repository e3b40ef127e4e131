"""Command ``adapt``: fit a gait (or a steering set) to one identified robot."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import click

from evogait.cli.common import FLOAT, SEED, Number, options, warn, workers_option
from evogait.errors import InputError
from evogait.evolve.config_bounds import MAX_GENERATIONS, MAX_PATH_CHARS, MAX_POPULATION_SIZE
from evogait.fitness import DIRECTIONS


def _label(text: str) -> str:
    """A folder-name part from a gait, set or robot file name."""
    stem = Path(text.removeprefix("stock:")).stem or text
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", stem)[:60] or "x"


def _command(gait, robot_path, set_spec, mass, minutes, generations, seed, compensate,
             direction, population, trials, duration, candidate_trials) -> str:  # fmt: skip
    """The command line of these settings, flags in one order (the outputs' provenance)."""
    args = ["evogait", "adapt", *([gait] if gait is not None else []), "--robot", robot_path]
    if set_spec is not None:
        args += ["--set", set_spec]
    args += ["--mass", f"{mass:g}", "--seed", str(seed)]
    args += ["--generations", str(generations)] if generations else ["--minutes", f"{minutes:g}"]
    args += ["--compensate" if compensate else "--no-compensate"]
    if direction is not None:
        args += ["--direction", direction]
    args += ["--population", str(population), "--trials", str(trials)]
    args += ["--duration", f"{duration:g}", "--candidate-trials", str(candidate_trials)]
    return shlex.join(args)


@click.command()
@click.argument("gait_spec", metavar="GAIT", required=False)
@click.option(
    "--robot",
    "robot_path",
    required=True,
    help="Robot file (.toml) of the robot to adapt to: `evogait identify --per-servo` "
    "writes one with each servo's values and their uncertainty.",
)
@click.option(
    "--set",
    "set_spec",
    default=None,
    help="Adapt every gait of a steering set instead of GAIT (builtin, stock:FILE.mtn or "
    "a set .toml); the budget is split between its searched gaits, and OUT/set/set.toml "
    "is the adapted set `evogait export --set` takes. Turns are compensated only.",
)
@click.option(
    "--mass",
    type=Number(float, 0.0),
    default=None,
    help="Total robot mass in kg (default: the robot's physical mass, 1.7 kg for the Type A).",
)
@click.option(
    "--minutes",
    type=FLOAT,
    default=30.0,
    show_default=True,
    help="Budget on this machine (above 0, at most 600), turned into generations once, "
    "when OUT is made (one generation is timed): a rerun does the same generations.",
)
@click.option(
    "--generations",
    type=Number(int, 1, MAX_GENERATIONS),
    default=None,
    help="Exact CMA-ES generations per gait instead of --minutes (the same result on any machine).",
)
@click.option("--seed", type=SEED, default=0, show_default=True, help="Root seed.")
@click.option(
    "--out",
    "out_dir",
    default=None,
    help="Folder of the adaptation (default runs/adapt-ROBOT-GAIT-sSEED); an adaptation "
    "already there is continued (same settings only), anything else refused.",
)
@click.option(
    "--compensate/--no-compensate",
    default=True,
    show_default=True,
    help="Search on the robot every servo at its smallest latency and write the gait with "
    "each servo's column sent earlier by its extra delay; off: search on the robot as "
    "identified and write the gait as found.",
)
@click.option(
    "--direction",
    type=click.Choice(list(DIRECTIONS)),
    default=None,
    help="Which way GAIT walks (forward: the fast walk's symmetric genome; the others "
    "the steering walks' free genome). Default: a steering built-in's own, else forward.",
)
@click.option(
    "--population",
    type=Number(int, 2, MAX_POPULATION_SIZE),
    default=16,
    show_default=True,
    help="CMA-ES population.",
)
@click.option(
    "--trials",
    type=Number(int, 1, 256),  # robust.aggregate.MAX_TRIALS
    default=6,
    show_default=True,
    help="Trials every member meets per generation (K), drawn around the identified robot.",
)
@click.option(
    "--duration",
    type=Number(float, 0.024, 3600.0),
    default=10.0,
    show_default=True,
    help="Simulated seconds of each rollout (the trials on the robot are 10 s).",
)
@click.option(
    "--candidate-trials",
    type=Number(int, 1, 1000),
    default=20,
    show_default=True,
    help="Trials every candidate is scored on (M): residual ones for its simulated speed, "
    "new ones of the search's ranges for the choice of the adapted gait.",
)
@workers_option
def adapt(
    gait_spec, robot_path, set_spec, mass, minutes, generations, seed, out_dir, compensate,
    direction, population, trials, duration, candidate_trials, workers,
) -> None:  # fmt: skip
    """Adapt GAIT (a built-in name or a gait file) to one identified robot.

    A short CMA-ES search from GAIT on the robot of --robot, every member scored on
    trials drawn around the identified values (their uncertainty), over what the stand
    does not see (the torso's centre of mass) and what no calibration fixes (floor,
    battery, start pose); the adapted gait is the candidate (the search's best, its
    start, CMA-ES's mean, the last generations' members) of the highest fitness on new
    trials drawn as the search's were. Writes OUT/adapted.json, the candidates for
    trials on the robot (OUT/candidates/) and the run (OUT/run/).
    Rerunning the same command after a kill continues it.
    """
    from evogait.adapt.session import AdaptSettings
    from evogait.adapt.session import adapt as run_adapt
    from evogait.cli.progress import evolve_progress
    from evogait.robot import ROBOTS
    from evogait.robot.file import load_robot_file

    if not robot_path.endswith(".toml") and not Path(robot_path).is_file():
        raise InputError(
            f"--robot takes a robot file (.toml) of the robot to adapt to, got {robot_path!r:.80}"
        )
    rf = load_robot_file(robot_path)
    mass_kg = ROBOTS[rf.robot].physical_mass_kg if mass is None else options(mass=mass).mass_kg
    command = _command(
        gait_spec, robot_path, set_spec, mass_kg, minutes, generations, seed, compensate,
        direction, population, trials, duration, candidate_trials,
    )  # fmt: skip
    settings = AdaptSettings(
        robot_file=robot_path,
        gait=gait_spec,
        set=set_spec,
        mass_kg=float(mass_kg),
        minutes=float(minutes),
        generations=generations,
        seed=seed,
        compensate=compensate,
        direction=direction,
        population=population,
        trials=trials,
        duration_s=float(duration),
        candidate_trials=candidate_trials,
    )
    if out_dir is None:
        what = gait_spec if set_spec is None else f"set-{_label(set_spec)}"
        out_dir = f"runs/adapt-{_label(robot_path)}-{_label(what or 'x')}-s{seed}"
    if "\x00" in out_dir or len(out_dir) > MAX_PATH_CHARS:
        raise InputError(f"--out must be a folder name without NUL, <= {MAX_PATH_CHARS} chars")
    say = lambda line: click.echo(f"evogait adapt: {line}", err=True)  # noqa: E731
    try:
        with evolve_progress() as progress_fn:
            result = run_adapt(
                out_dir, settings, command=command, workers=workers or 2,
                progress_fn=progress_fn, say_fn=say, warn_fn=warn,
            )  # fmt: skip
    except KeyboardInterrupt:
        click.echo(f"interrupted; run the same command again to continue {out_dir}", err=True)
        raise click.exceptions.Exit(130) from None
    for job in result["jobs"]:
        click.echo(_done_line(job))
    if result["set"] is not None:
        click.echo(
            f"set: {Path(result['set']) / 'set.toml'} (evogait export --format mtn-set "
            f"--set {Path(result['set']) / 'set.toml'} --base MY.mtn)"
        )


def _done_line(job: dict) -> str:
    what = job["role"] or "gait"
    score = job.get("score")
    if not score:
        return f"{what}: compensated, not searched -> {job['adapted']}"

    def of(d: dict) -> str:
        fit = "n/a" if d["fitness"] is None else f"{d['fitness']:+.4f}"
        return (
            f"fitness {fit}, forward {100 * d['speed_m_s']:.1f} +- "
            f"{100 * d['speed_sd_m_s']:.1f} cm/s, fell {d['fall_rate']:.0%}"
        )

    # (an adaptation written before the choice on new trials handed on its result)
    chosen, adapted = score.get("chosen", "result"), score.get("adapted", score.get("result"))
    return (
        f"{what}: {job['generations']} generations; on {score['trials']} residual trials "
        f"start {of(score['start'])}; adapted ({chosen}) {of(adapted)} -> {job['adapted']}"
    )


COMMANDS = (adapt,)
