"""Command ``drive``: walk to a goal in simulation (``--goal``), or steer the robot (``--port``).

``--goal X,Y`` drives the simulated robot with the goal-seeking controller
(``steer.drive``): on the nominal robot, or with ``--trials N`` on N random variants
(trial t of ``--seed`` drawn as ``evogait robustness`` draws it), and prints each trial
and the reached fraction with its Wilson 95 % lower bound. ``--port DEV`` plays the
steering set on the robot from arrow keys (or a ``--keys`` script) through
``live.steering.drive_robot``.
"""

from __future__ import annotations

import json
import os

import click

from evogait.cli.common import (
    SEED,
    Number,
    RobotChoice,
    mass_option_kg,
    ranges_option,
    robot_option,
    robot_params,
    servo_option,
    shown_value,
    workers_option,
)
from evogait.cli.robot_options import baud_option, calibration_option, latency_option
from evogait.errors import InputError
from evogait.robot.params import PRESETS_KG

DRIVE_PRESET = "physical"
"""Mass preset when neither --mass nor --preset is given: the steering gaits' 1.7 kg."""
_preset_option = click.option(
    "--preset",
    "preset_name",
    default=None,
    help=f"Mass preset: {', '.join(f'{k} ({v} kg)' for k, v in PRESETS_KG.items())}. "
    f"Default: {DRIVE_PRESET}, the mass the steering gaits were made for.",
)
MAX_DRIVE_TRIALS = 10_000
"""Most random variants (robust.robustness.MAX_TRIALS; not imported: mujoco)."""


class GoalType(click.ParamType):
    """``X,Y``: two finite numbers in m (the start frame: X ahead, Y to the left)."""

    name = "X,Y"
    _number = Number(float, -100.0, 100.0)  # steer.drive.MAX_GOAL_M

    def convert(self, value, param, ctx):  # noqa: ANN001, ANN201 - click's signature
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        if len(parts) != 2:
            self.fail(
                f"{shown_value(str(value))} is not X,Y (two numbers in m, e.g. 1.5,1.0)", param, ctx
            )
        return tuple(self._number.convert(p, param, ctx) for p in parts)


@click.command("drive")
@click.option(
    "--goal", type=GoalType(), default=None, help="Walk to X,Y m (X ahead, Y to the left)."
)
@click.option(
    "--set",
    "set_spec",
    default="builtin",
    show_default=True,
    help="Steering set: builtin, stock:FILE.mtn (a stock Type A motion file) or a set .toml.",
)
@robot_option
@mass_option_kg
@_preset_option
@servo_option
@click.option(
    "--trials",
    type=Number(int, 1, MAX_DRIVE_TRIALS),
    default=None,
    help="Drive on this many random variants (default: the nominal robot only).",
)
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the variants.")
@ranges_option
@click.option(
    "--max-time",
    type=Number(float, 1.0, 3000.0),  # steer.drive.MAX_TIME_S
    default=90.0,
    show_default=True,
    help="Simulated seconds a drive may take.",
)
@click.option(
    "--tolerance",
    type=Number(float, 0.01, 10.0),
    default=0.15,
    show_default=True,
    help="Reached: standing within this many m of the goal.",
)
@workers_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--video", "video_path", default=None, help="Render the first trial to an MP4.")
@click.option("--force", is_flag=True, help="Overwrite an existing --video file.")
@click.option(
    "--port", default=None, help="Drive the robot on this serial device instead (no --goal)."
)
@baud_option
@latency_option
@calibration_option
@click.option(
    "--keys",
    default=None,
    help="With --port: a scripted key sequence, e.g. up*4,left*2,none*2 (default: the "
    "arrow keys of this terminal).",
)
def drive(
    goal, set_spec, robot, mass, preset_name, servo, trials, seed, ranges_file, max_time,
    tolerance, workers, as_json, video_path, force, port, baud, latency_ms, calibration_path,
    keys,
) -> None:  # fmt: skip
    """Walk to a goal in simulation (--goal X,Y) or steer the robot (--port DEV)."""
    if goal is not None and port is not None:
        raise InputError("give --goal (drive in simulation) or --port (the robot), not both")
    if goal is None and port is None:
        raise InputError("give --goal X,Y to drive in simulation, or --port DEV for the robot")
    if port is not None:
        only_sim = (("--trials", trials), ("--ranges", ranges_file), ("--video", video_path))
        extra = [f for f, v in only_sim if v is not None]
        if extra:
            raise InputError(f"{', '.join(extra)}: only in simulation (--goal), not with --port")
        _drive_robot(set_spec, port, baud, latency_ms, calibration_path, keys)
        return
    extra = [f for f, v in (("--keys", keys), ("--calibration", calibration_path)) if v]
    if extra:
        raise InputError(f"{', '.join(extra)}: only with --port (the robot), not with --goal")
    if ranges_file is not None and trials is None:
        raise InputError("--ranges: the ranges of the random variants, give --trials N too")
    _drive_sim(
        goal, set_spec, robot, mass, preset_name, servo, trials, seed, ranges_file, max_time,
        tolerance, workers, as_json, video_path, force,
    )  # fmt: skip


def _drive_robot(set_spec, port, baud, latency_ms, calibration_path, keys) -> None:  # noqa: ANN001
    from evogait.live import steering as driver
    from evogait.live.bus import Bus
    from evogait.live.stop import StopOnSignal
    from evogait.steer import load_set
    from evogait.transfer.calibration import load_calibration

    gaits = load_set(set_spec)
    calibration = load_calibration(calibration_path, gaits.spec)
    source = driver.parse_keys(keys) if keys is not None else driver.terminal_keys()

    def log(line: str) -> None:
        click.echo(f"evogait: {line}", err=True)

    with StopOnSignal() as stop, Bus(port, baud, latency_ms, calibration.spec) as bus:
        report = driver.drive_robot(
            bus, gaits, calibration, source, speed=None, step_ms=24.0, stop=stop, log_fn=log
        )
    click.echo(report.summary)


def _drive_sim(
    goal, set_spec, robot: RobotChoice, mass, preset_name, servo, trials, seed, ranges_file,
    max_time, tolerance, workers, as_json, video_path, force,
) -> None:  # fmt: skip  # noqa: ANN001
    from evogait.outputs import check_output
    from evogait.robust.config import NAMED_RANGES, resolve_ranges
    from evogait.steer import load_set
    from evogait.steer.controller import effects_to_arrays
    from evogait.steer.drive import (
        DriveConfig,
        drive_trials,
        summary,
        trial_robots,
    )
    from evogait.steer.effects import measure_effects

    if video_path is not None:
        if not video_path.lower().endswith(".mp4"):
            raise InputError(f"--video must name an .mp4 file, got {video_path}")
        files = (set_spec.removeprefix("stock:"), ranges_file)
        inputs = [p for p in files if p and p not in NAMED_RANGES]
        check_output(video_path, force=force, inputs=inputs)
        from evogait.viz import deps

        deps.require(*deps.VIDEO_MODULES)
    cfg = DriveConfig(goal, max_time_s=max_time, tolerance_m=tolerance)
    if mass is None and preset_name is None:
        preset_name = DRIVE_PRESET
    params = robot_params(mass, preset_name, robot, servo)
    ranges = resolve_ranges(ranges_file)
    gaits = load_set(set_spec)
    if video_path is not None:  # the files the set was read from are inputs too
        check_output(video_path, force=force, inputs=[*inputs, *map(str, gaits.files)])
    effects = measure_effects(gaits, params)
    robots = trial_robots(params, trials, seed, ranges)
    num_workers = workers or min(len(robots), os.cpu_count() or 1)

    def progress(done: int, total: int) -> None:
        if total > 1 and not as_json:
            click.echo(f"drive: {done}/{total} trials", err=True)

    results = drive_trials(gaits, robots, cfg, effects, num_workers, progress)
    video = None
    if video_path is not None:
        from evogait.viz.drive_video import render_drive_video

        first = "nominal robot" if trials is None else "trial 0"
        title = f"{gaits.name} to ({goal[0]:.2f}, {goal[1]:.2f}) m, {first}"
        video = render_drive_video(results[0], robots[0], video_path, title, tolerance)
    doc = {
        "goal_m": list(goal),
        "set": set_spec,
        "robot": params.name,
        "mass_kg": params.mass_kg,
        "max_time_s": max_time,
        "tolerance_m": tolerance,
        "trials": trials,
        "seed": None if trials is None else seed,
        "ranges": None if trials is None else ranges_file or "default",
        "effects": effects_to_arrays(effects),
        "summary": summary(results),
        "per_trial": [r.to_json() for r in results],
        "video": None if video is None else video["path"],
    }
    if as_json:
        click.echo(json.dumps(doc, allow_nan=False))
        return
    click.echo(_format(doc))


def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _format(doc: dict) -> str:
    where = "the nominal robot"
    if doc["trials"] is not None:
        where = f"{doc['trials']} random variants ({doc['ranges']} ranges)"
    lines = [
        f"{doc['set']} to ({doc['goal_m'][0]:g}, {doc['goal_m'][1]:g}) m on {where} of "
        f"{doc['robot']} at {doc['mass_kg']:.2f} kg (at most {doc['max_time_s']:g} s, "
        f"within {doc['tolerance_m']:g} m)"
    ]
    for k, t in enumerate(doc["per_trial"]):
        verdict = "reached" if t["reached"] else "FELL" if t["fell"] else "missed"
        when = t["time_to_reach_s"] if t["reached"] else t["time_s"]
        roles = ", ".join(r["role"] for r in t["roles"]) or "none"
        if len(roles) > 30:
            roles = roles[:27] + "..."
        lines.append(
            f"  trial {k:>3}: {verdict:<7} at {when:6.2f} s, error {t['final_error_m']:.3f} m "
            f"(at {t['final_x_m']:+.3f}, {t['final_y_m']:+.3f}); {roles}"
        )
    s = doc["summary"]
    lo, hi = s["reached_ci95"]
    lines.append(
        f"reached {s['reached']}/{s['trials']} ({s['reached_fraction']:.0%}, Wilson 95 % "
        f"{lo:.3f}-{hi:.3f}); median time {_num(s['median_time_to_reach_s'], '.2f')} s, "
        f"median error {_num(s['median_final_error_m'], '.3f')} m; falls {s['falls']}"
    )
    if doc["video"]:
        lines.append(f"video: {doc['video']}")
    return "\n".join(lines)


COMMANDS = (drive,)
