"""Commands ``model``, ``simulate``, ``evolve`` and ``resume``: the robot, a gait, a run."""

from __future__ import annotations

import json

import click

from evogait.cli.common import (
    FLOAT,
    SEED,
    Number,
    RobotChoice,
    RobotType,
    allow_pickle_option,
    cycles_option,
    mass_option_kg,
    options,
    preset_option,
    robot_option,
    robot_params,
    servo_option,
    warn,
    workers_option,
)
from evogait.errors import InputError
from evogait.evaluate import BACKENDS
from evogait.evolve.config import MAX_GENERATIONS, MAX_POPULATION_SIZE
from evogait.robot import ROBOTS

_runrobot_option = click.option(
    "--robot",
    type=RobotType(),
    default=None,
    help="Robot model, overriding the config's [simulation] robot and model: a name "
    f"({', '.join(ROBOTS)}; the plain robot) or a robot file (.toml; its robot and "
    "identified parameters, recorded in config.json). Default: the config's.",
)
_backend_option = click.option(
    "--backend",
    type=click.Choice(list(BACKENDS)),
    default=None,
    help="Evaluation backend (default threads); the CPU backends give identical results, warp "
    "(MuJoCo Warp, GPU) close ones.",
)
_log_option = click.option(
    "--log",
    type=click.Choice(["tensorboard"]),
    default=None,
    help="Also log each generation's row and the stage bests' figures as TensorBoard "
    "events in RUN/tensorboard/ (the config's [logging]; metrics.jsonl is always written).",
)
_address_option = click.option(
    "--address", default=None, help="Ray cluster address HOST:PORT or 'auto' (--backend ray)."
)

_GAIN_FIELDS = ("knee", "ankle_pitch", "hip_roll", "ankle_roll")  # balance.law.GAIN_NAMES
_BALANCE_NUMBERS = {
    **{name: Number(float, -8.0, 8.0) for name in _GAIN_FIELDS},  # balance.law.MAX_GAIN
    "filter": Number(float, 1 / 256, 1.0),
    "limit_ticks": Number(int, 0, 255),  # balance.law.MAX_LIMIT_TICKS
}


INPUT_FILES = "evogait.input_files"
"""``click.Context.meta`` key: files a flag's type read (a command's inputs, never outputs)."""


def flag_inputs() -> list[str]:
    """The files the flags of the running command read (``--balance FILE.toml``), which
    are its inputs as its arguments are; empty outside a command."""
    ctx = click.get_current_context(silent=True)
    return list(ctx.meta.get(INPUT_FILES, ())) if ctx is not None else []


class BalanceType(click.ParamType):
    """``--balance``: on, off, four gains, NAME=VALUE pairs or a [balance] file.

    Converts to "on" (the gait's own gains, else the defaults), or a BalanceConfig.
    """

    name = "on|off|GAINS|FILE.toml"

    def convert(self, value, param, ctx):  # noqa: ANN001, ANN201 - click's signature
        from evogait.balance.config import BalanceConfig, load_balance, parse_balance

        if isinstance(value, BalanceConfig) or value == "on":
            return value
        text = str(value).strip()
        if text == "off":
            return BalanceConfig()
        if text.endswith((".toml", ".json")):
            try:
                loaded = load_balance(text)
            except InputError as exc:
                self.fail(str(exc), param, ctx)
            if ctx is not None:
                ctx.meta.setdefault(INPUT_FILES, []).append(text)
            return loaded
        parts = [part.strip() for part in text.split(",")]
        if all("=" in part for part in parts):
            table: dict = {}
            for part in parts:
                key, _, number = (x.strip() for x in part.partition("="))
                if key not in _BALANCE_NUMBERS:
                    self.fail(
                        f"{key[:40]!r} is not one of {', '.join(_BALANCE_NUMBERS)}", param, ctx
                    )
                if key in table:
                    self.fail(f"{key} given twice", param, ctx)
                table[key] = _BALANCE_NUMBERS[key].convert(number, param, ctx)
            return parse_balance({"enabled": True, **table}, "--balance")
        if len(parts) != len(_GAIN_FIELDS) or any("=" in part for part in parts):
            self.fail(
                f"{text[:40]!r}: give on, off, four gains "
                f"{','.join(_GAIN_FIELDS).upper()} (ticks per count), NAME=VALUE pairs or a "
                ".toml file",
                param,
                ctx,
            )
        gains = {
            n: _BALANCE_NUMBERS[n].convert(v, param, ctx)
            for n, v in zip(_GAIN_FIELDS, parts, strict=True)
        }
        return parse_balance({"enabled": True, **gains}, "--balance")


balance_option = click.option(
    "--balance",
    type=BalanceType(),
    is_flag=False,
    flag_value="on",
    default=None,
    help="Gyro balance while the gait plays (simulated GS-12 on the torso, the Robotis "
    "law): --balance or 'on' (the gait file's meta.balance gains, else the defaults), "
    "'off', four gains KNEE,ANKLE_PITCH,HIP_ROLL,ANKLE_ROLL in ticks per ADC count, "
    "NAME=VALUE pairs (the gains, filter, limit_ticks) or a file with a [balance] table. "
    "Default: the gait file's meta.balance, else off.",
)


@click.command()
@robot_option
@mass_option_kg
@preset_option
@click.option("--xml", is_flag=True, help="Print the compiled MJCF instead of the summary.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def model(
    robot: RobotChoice, mass: float | None, preset_name: str | None, xml: bool, as_json: bool
) -> None:
    """Summarise the simulated robot (bodies, joints with IDs, actuators, mass, height)."""
    from evogait.robot.build import build_model, build_xml
    from evogait.robot.summary import format_summary, model_summary

    params = robot_params(mass, preset_name, robot)
    if xml:
        click.echo(build_xml(params), nl=False)
        return
    summary = model_summary(build_model(params))
    click.echo(json.dumps(summary, indent=2) if as_json else format_summary(summary))


@click.command()
@click.option(
    "--gait",
    "gait_spec",
    default="original",
    show_default=True,
    help="Built-in gait name or gait file (JSON).",
)
@robot_option
@mass_option_kg
@preset_option
@cycles_option()
@click.option(
    "--moving-speed",
    type=Number(int, 0, 1023),
    default=0,
    show_default=True,
    help="AX-12 moving-speed register for every servo (0 = maximum, 1..1023).",
)
@servo_option
@click.option(
    "--duration",
    type=FLOAT,
    default=None,
    help="Play the gait for this many simulated seconds instead of --cycles cycles "
    "(prints its speed too).",
)
@click.option(
    "--plan",
    "plan_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Play a drive plan (TOML: [[steps]] of gait + cycles or seconds, with transitions) "
    "instead of --gait; --cycles and --duration do not apply.",
)
@balance_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
def simulate(
    gait_spec: str,
    robot: RobotChoice,
    mass: float | None,
    preset_name: str | None,
    cycles: int,
    moving_speed: int,
    servo: str,
    duration: float | None,
    plan_path: str | None,
    balance,  # noqa: ANN001 - BalanceType's value
    as_json: bool,
) -> None:
    """Play a gait (or a drive plan) on the simulated robot and print the thesis' metrics."""
    from dataclasses import replace

    from evogait.balance.config import balance_for
    from evogait.gait import load_gait
    from evogait.score import score_batch
    from evogait.sim.config import MAX_SIMULATED_S
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario
    from evogait.walkcheck import check_of

    params = robot_params(mass, preset_name, robot, servo)
    options(cycles=cycles, moving_speed=moving_speed, duration=duration)
    params = replace(params, servo=replace(params.servo, moving_speed=moving_speed))
    if plan_path is not None:
        if balance is not None:
            raise InputError("--balance plays with --gait; drive plans play open loop")
        _simulate_plan(plan_path, gait_spec, cycles, duration, params, as_json)
        return
    gait = load_gait(gait_spec)
    balance = balance_for(balance, gait_spec)
    if duration is None and cycles * gait.period_s > MAX_SIMULATED_S:
        raise InputError(
            f"--cycles {cycles} of {gait.period_s:.6g} s is {cycles * gait.period_s:.6g} s of "
            f"simulation; at most {MAX_SIMULATED_S:g} s"
        )
    with Simulator() as sim:
        from evogait.balance.loop import run_balanced

        scenario = Scenario(robot=params, num_cycles=cycles, duration_s=duration)
        (traj,) = run_balanced(sim, [gait], scenario, balance)  # off: sim.run
        (scored,) = score_batch([traj], [gait], scenario)
    # The run's metrics as evaluation computes them (score), less what only a run uses.
    result = {k: v for k, v in scored.metrics.items() if k not in ("fitness", "sim_steps")}
    result["gait"] = gait_spec
    result["period_s"] = float(gait.period_s)
    result["walk"] = check_of(traj, scored.z_fall_m)  # at every physics step
    if balance.enabled:
        result["balance"] = {**balance.model_dump(mode="json"), **traj.extra["balance"]}
    if as_json:
        click.echo(json.dumps(result, allow_nan=False))
        return
    click.echo(_format_metrics(result))


def _simulate_plan(plan_path, gait_spec, cycles, duration, params, as_json) -> None:  # noqa: ANN001
    from evogait.sim.config import MAX_SIMULATED_S
    from evogait.steer.plan import compile_plan, load_plan, play_timeline

    if gait_spec != "original" or cycles != 5 or duration is not None:
        raise InputError(
            "--plan plays the plan's own gaits and length: no --gait, --cycles, --duration"
        )
    timeline = compile_plan(load_plan(plan_path))
    if timeline.period_s > MAX_SIMULATED_S:
        raise InputError(
            f"{plan_path}: the plan plays {timeline.period_s:.6g} s; at most {MAX_SIMULATED_S:g} s"
        )
    result = play_timeline(timeline, params)
    result["plan"] = plan_path
    if as_json:
        click.echo(json.dumps(result, allow_nan=False))
        return
    for seg in result["segments"]:
        click.echo(f"{seg['start_s']:7.2f} - {seg['end_s']:7.2f} s  {seg['label']}")
    verdict = f"FELL at {result['time_to_fall_s']:.2f} s" if result["fell"] else "stood"
    click.echo(
        f"{result['length_s']:.2f} s: {verdict}"
        f"; dx {result['dx_m']:+.3f} m, dy {result['dy_m']:+.3f} m, "
        f"heading {result['heading_change_deg']:+.1f} deg"
    )


def _run_and_report(
    run_dir, execution: dict | None = None, allow_pickle: bool = False, log: str | None = None
) -> None:
    from evogait.cli.progress import evolve_progress
    from evogait.evolve.runner import run_evolution

    try:
        with evolve_progress() as progress_fn:
            result = run_evolution(
                run_dir,
                progress_fn=progress_fn,
                execution=execution,
                allow_pickle=allow_pickle,
                warn_fn=warn,
                tensorboard=True if log == "tensorboard" else None,
            )
    except KeyboardInterrupt:
        click.echo(f"interrupted; continue with: evogait resume {run_dir}", err=True)
        raise click.exceptions.Exit(130) from None
    click.echo(done_line(result))


def done_line(result: dict) -> str:
    """The end-of-run summary of ``run_evolution``'s result (its last log row).

    A run in which no candidate was stable (every fitness -inf: unstable physics, so
    ``best_fitness`` is None) completed all the same: the line says so, and the status
    stays 0 (the run is not bad input; its best.json is a gait no better than the rest).
    """
    if result["best_fitness"] is None:
        return (
            "done: no candidate was stable (every fitness -inf: unstable physics); "
            f"best.json holds one, no better than the rest -> {result['best_path']}"
        )

    def m(key: str) -> str:
        return "n/a" if result.get(key) is None else f"{result[key]:.3f} m"

    return (
        f"done: best fitness {result['best_fitness']:+.4f}, distance {m('best_distance_m')}, "
        f"ABS {m('best_abs_m')} -> {result['best_path']}"
    )


@click.command()
@click.argument("config", required=False)
@click.option("--out", "out_dir", default=None, help="Run directory (default: runs/<name>-<time>).")
@click.option("--seed", type=SEED, default=None, help="Root seed (overrides the config).")
@click.option(
    "--generations",
    type=Number(int, 1, MAX_GENERATIONS),
    default=None,
    help="Generations of every stage.",
)
@click.option(
    "--population", type=Number(int, 1, MAX_POPULATION_SIZE), default=None, help="Population size."
)
@_runrobot_option
@workers_option
@_backend_option
@_address_option
@_log_option
@allow_pickle_option
def evolve(
    config, out_dir, seed, generations, population, robot, workers, backend, address, log,
    allow_pickle,
) -> None:  # fmt: skip
    """Evolve a gait with the thesis' GA (built-in quick default without CONFIG)."""
    import time as _time
    from pathlib import Path

    from evogait.evolve.config import MAX_PATH_CHARS, QUICK, load_config, with_overrides
    from evogait.evolve.runner import create_run

    cfg = with_overrides(
        QUICK if config is None else load_config(config),
        {
            "seed": seed,
            "population_size": population,
            "robot": None if robot is None else robot.name,
            "simulation.model": None if robot is None else robot.model.model_dump(mode="json"),
            "workers": workers,
            "backend": backend,
            "address": address,
            "generations": generations,
            "logging.tensorboard": True if log == "tensorboard" else None,
        },
        "command line" if config is None else config,
        flags={
            "population_size": "--population",
            "simulation.model": "--robot",
            "logging.tensorboard": "--log",
        },
    )
    if out_dir is not None and ("\x00" in out_dir or len(out_dir) > MAX_PATH_CHARS):
        raise InputError(f"--out must be a folder name without NUL, <= {MAX_PATH_CHARS} chars")
    if cfg.evaluation.backend == "ray":
        from evogait.evaluate.ray import check_available

        check_available(cfg.evaluation.address)
    if cfg.evaluation.backend == "warp":
        from evogait.evaluate.warp import check_available as check_warp

        check_warp(cfg.evaluation.device)
    out = Path(out_dir or f"runs/{cfg.name}-{_time.strftime('%Y%m%d-%H%M%S')}")
    run_dir = create_run(cfg, out, allow_pickle=allow_pickle)
    if robot is not None and robot.file is not None:
        # Provenance only: config.json holds the parameters the run uses.
        from evogait.robot.file import save_robot_file

        save_robot_file(robot.file, Path(run_dir) / "robot.toml")
    click.echo(f"run directory: {run_dir}", err=True)
    _run_and_report(run_dir, allow_pickle=allow_pickle)


@click.command()
@click.argument("run_dir")
@workers_option
@_backend_option
@_address_option
@_log_option
@allow_pickle_option
def resume(run_dir, workers, backend, address, log, allow_pickle) -> None:
    """Continue an interrupted run from its newest intact checkpoint (on any backend)."""
    execution = {
        k: v
        for k, v in (("workers", workers), ("backend", backend), ("address", address))
        if v is not None
    }
    _run_and_report(run_dir, execution or None, allow_pickle, log)


def _format_metrics(r: dict) -> str:
    fall = f"yes, at {r['time_to_fall_s']:.2f} s" if r["fell"] else "no"
    zmp = "n/a" if r["zmp_error_m"] is None else f"{r['zmp_error_m'] * 1000:.1f} mm"
    played = (  # :g: a 25 ms play is 0.025 s, not 0.0
        f"{r['play_s']:g} s of {r['period_s']:.2f} s cycles"
        if "speed_m_s" in r
        else f"{r['cycles']} cycles of {r['period_s']:.2f} s"
    )
    rows = [
        f"gait {r['gait']} on a {r['mass_kg']:.2f} kg robot, {played} "
        f"({r['sim_time_s']:g} s simulated)",
        f"  distance (eq. 2.4)        {r['distance_m']:+.3f} m",
        f"  dx, dy                    {r['dx_m']:+.3f} m, {r['dy_m']:+.3f} m",
        f"  straightness (eq. 4.1)    {r['straightness_m']:+.3f} m",
        f"  fell                      {fall}",
        f"  backwards sway ABS (4.3)  {r['abs_m']:.3f} m",
        f"  ZMP error                 {zmp}",
        f"  energy                    {r['energy_j']:.2f} J",
        f"  heading change            {r['heading_change_deg']:+.1f} deg (+ = left)",
        f"  cycle continuity          {r['cycle_continuity_rad']:.3f} rad",
    ]
    if "speed_m_s" in r:  # a timed run (--duration)
        speed = "n/a" if r["speed_m_s"] is None else f"{r['speed_m_s']:+.4f} m/s"
        rows.append(f"  speed (dx / time walked)  {speed}")
    if "balance" in r:
        b = r["balance"]
        rows.append(
            f"  balance (gyro)            gains {b['knee']:g}/{b['ankle_pitch']:g}/"
            f"{b['hip_roll']:g}/{b['ankle_roll']:g} (knee/ankle pitch/hip roll/ankle roll), "
            f"filter {b['filter']:g}, limit {b['limit_ticks']} ticks; largest offset "
            f"{b['max_offset_ticks']} ticks"
        )
    if r.get("walk") is not None:
        from evogait.walkcheck import describe

        rows.append(f"  {describe(r['walk'])}")
    if r["unstable"]:
        rows.append(f"  WARNING: {r['error']}")
    return "\n".join(rows)


COMMANDS = (model, simulate, evolve, resume)
