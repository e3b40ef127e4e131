"""Command ``trials``: confirm an adaptation on the robot with a few trials.

Plays candidates of ``evogait adapt``'s set one after the other, each chosen by Bayesian
optimisation over the set with the simulated speeds as the prior
(``evogait.adapt.choose``), asks the operator on the terminal how far each walked, and
writes ``OUT/trials.json`` and ``OUT/chosen.json`` after every answer
(``evogait.live.trials``). A rerun with the same OUT goes on after the last answer.
"""

from __future__ import annotations

import shlex
import sys

import click

from evogait.cli.common import Number, warn
from evogait.cli.robot_options import (
    baud_option,
    calibration_option,
    clamp_option,
    latency_option,
    port_option,
    speed_option,
    step_ms_or_default,
    step_option,
)


def _ask(prompt: str) -> str | None:
    """The prompt on stderr, one line from stdin; None at the end of input."""
    click.echo(prompt, err=True, nl=False)
    line = sys.stdin.readline()
    if not sys.stdin.isatty():  # the answer was not echoed: show it, end the line
        click.echo(line.rstrip("\n"), err=True)
    return line or None


@click.command("trials")
@port_option
@click.option(
    "--candidates",
    "candidates_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Candidate set written by `evogait adapt` (a folder holding candidates.json).",
)
@click.option(
    "--out",
    required=True,
    type=click.Path(),
    help="Folder for trials.json and chosen.json; a folder of earlier trials of the same "
    "set is resumed after its last answered trial.",
)
@click.option(
    "--max-trials",
    type=Number(int, 1, 1000),
    default=10,
    show_default=True,
    help="Most trials in all (a resumed folder's included).",
)
@click.option(
    "--seconds",
    type=Number(float, 0.001, 600.0),
    default=10.0,
    show_default=True,
    help="Play time of each trial in s (rounded to whole gait cycles).",
)
@click.option(
    "--fall-speed-m-s",
    "fall_speed_m_s",
    type=Number(float, -1.0, 1.0),
    default=0.0,
    show_default=True,
    help="Speed a fall counts as in the model, m/s (a fallen gait is never chosen).",
)
@calibration_option
@baud_option
@latency_option
@speed_option
@step_option
@clamp_option
def trials(
    port: str,
    candidates_dir: str,
    out: str,
    max_trials: int,
    seconds: float,
    fall_speed_m_s: float,
    calibration_path: str | None,
    baud: int,
    latency_ms: float,
    speed: int | None,
    step_ms: float | None,
    clamp: bool,
) -> None:
    """Try candidates of an adaptation on the robot; the operator measures each walk.

    Each trial: slow ramp to the gait's first pose, --seconds of the gait, torque off,
    then the question: the distance walked forward in cm, or f if it fell (Ctrl-D or
    Ctrl-C stops). The next candidate is the one of the highest upper confidence bound;
    the trials stop when a measured speed reaches 0.9 x the best predicted one, or
    after --max-trials.
    """
    from evogait import __version__
    from evogait.adapt.candidates import read_candidates
    from evogait.live.bus import Bus
    from evogait.live.trials import (
        TrialSettings,
        cycles_for,
        finish_if_done,
        open_log,
        run_trials,
        trial_plans,
    )
    from evogait.robot import get_robot
    from evogait.transfer.calibration import load_calibration
    from evogait.transfer.playback import speed_shortfall

    settings = TrialSettings(
        max_trials=max_trials,
        seconds=seconds,
        fall_speed_m_s=fall_speed_m_s,
        speed=speed,
        step_ms=step_ms_or_default(step_ms),
        clamp=clamp,
    )
    # Everything that can be refused is refused before the port is opened.
    candidates = read_candidates(candidates_dir)
    spec = get_robot(candidates.robot)
    calibration = load_calibration(calibration_path, spec, "the candidate set's robot")
    plans = trial_plans(candidates, calibration, settings)
    for c, plan in zip(candidates.candidates, plans, strict=True):
        if plan.num_clamped:
            warn(f"{c.name}: --clamp clipped {plan.num_clamped} target(s) into the limits")
        shortfall = speed_shortfall(plan)
        if shortfall:
            warn(f"{c.name}: {shortfall}")
    flags = ["--candidates", candidates_dir, "--out", out, "--max-trials", str(max_trials)]
    flags += ["--seconds", f"{seconds:g}", "--fall-speed-m-s", f"{fall_speed_m_s:g}"]
    flags += ["--calibration", calibration_path] if calibration_path else []
    made_by = {
        "command": shlex.join(["evogait", "trials", "--port", port, *flags])[:2000],
        "evogait": __version__,
        "calibration": calibration.source,
    }
    inputs = [candidates_dir, *([calibration_path] if calibration_path else [])]
    log = open_log(out, candidates, settings, made_by, inputs=inputs)

    def say(line: str) -> None:
        click.echo(f"evogait: {line}", err=True)

    if not finish_if_done(log, say):  # a finished OUT needs no robot
        left = settings.max_trials - len(log.trials)
        longest = max(cycles_for(p, seconds)[1] for p in plans)
        say(
            f"{len(candidates.candidates)} candidates of {candidates.robot}; up to {left} "
            f"more trial(s), each a slow ramp, about {longest:.0f} s of walking and your answer"
        )
        with Bus(port, baud, latency_ms, spec) as bus:
            run_trials(bus, log, plans, _ask, log_fn=say)
    best = log.best
    stopped = log.stopped or {}
    if best is None:
        click.echo(f"no candidate walked: no {log.out_dir / 'chosen.json'} written")
    else:
        click.echo(
            f"chosen: {best['name']}, {100 * best['speed_m_s']:.1f} cm/s measured over "
            f"{best['seconds']:.1f} s (trial {best['trial']} of {len(log.trials)}); "
            f"wrote {log.out_dir / 'chosen.json'}"
        )
    click.echo(f"stopped: {stopped.get('message', '')}; log in {log.out_dir / 'trials.json'}")


COMMANDS = (trials,)
