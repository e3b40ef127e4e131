"""Command ``robustness``: how a gait fares on randomised physics."""

from __future__ import annotations

import json

import click

from evogait.cli.common import (
    COUNT,
    SEED,
    Number,
    mass_option_kg,
    preset_option,
    ranges_option,
    robot_option,
    robot_params,
    servo_option,
    workers_option,
)
from evogait.cli.run import balance_option
from evogait.errors import InputError


@click.command()
@click.argument("gait_spec", metavar="GAIT")
@click.option(
    "--trials",
    type=Number(int, 1, 10_000),  # robust.robustness.MAX_TRIALS (not imported: mujoco)
    default=30,
    show_default=True,
    help="Random variants.",
)
@robot_option
@mass_option_kg
@preset_option
@ranges_option
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the variants.")
@click.option(
    "--cycles",
    "num_cycles",
    type=COUNT,
    default=5,
    show_default=True,
    help="Gait cycles per trial.",
)
@click.option(
    "--sensitivity-steps",
    type=Number(int, 0, 50),  # robust.robustness.MAX_SWEEP_STEPS
    default=5,
    show_default=True,
    help="Points per range in the one-at-a-time sweep (0: none).",
)
@workers_option
@servo_option
@click.option(
    "--backend",
    type=click.Choice(["threads", "warp"]),
    default="threads",
    show_default=True,
    help="threads (CPU MuJoCo) or warp (every rollout in one MuJoCo Warp batch, on a GPU).",
)
@balance_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
def robustness(
    gait_spec, trials, robot, mass, preset_name, ranges_file, seed, num_cycles,
    sensitivity_steps, workers, servo, backend, balance, as_json,
) -> None:  # fmt: skip
    """Survival and speed of GAIT (built-in name or file) over randomised physics.

    With --robot FILE.toml the variants centre on the identified robot: scale ranges
    multiply its values; absolute ranges (e.g. latency) stay absolute.
    """
    from evogait.balance.config import balance_for
    from evogait.cli.progress import robustness_progress
    from evogait.gait import load_gait
    from evogait.robust import robustness as run_robustness
    from evogait.robust.config import resolve_ranges

    params = robot_params(mass, preset_name, robot, servo)
    ranges = resolve_ranges(ranges_file)
    gait = load_gait(gait_spec)
    balance = balance_for(balance, gait_spec)
    if balance.enabled and servo != "measured":
        # The formula servo's goals are continuous: no control period to close a loop on.
        raise InputError("--balance needs --servo measured (a controller with a period)")
    with robustness_progress() as progress_fn:
        result = run_robustness(
            gait,
            trials,
            params,
            ranges,
            seed,
            num_cycles=num_cycles,
            sensitivity_steps=sensitivity_steps,
            num_workers=workers,
            progress_fn=progress_fn,
            backend=backend,
            balance=balance,
        )
    result = {"gait": gait_spec, **result}
    if as_json:
        click.echo(json.dumps(result, allow_nan=False))
        return
    click.echo(_format(result))


def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _format(r: dict) -> str:
    lo, hi = r["success_ci95"]
    rows = [
        f"gait {r['gait']} on {r['trials']} variants of a {r['mass_kg']:.2f} kg robot "
        f"(seed {r['seed']}, {r['num_cycles']} cycles)",
        f"  survived            {r['survived']}/{r['trials']} = {r['success_rate']:.0%} "
        f"(95 % CI {lo:.0%}-{hi:.0%})",
    ]
    for key, label, fmt in (
        ("dx_m", "dx (m)", "+.3f"),
        ("speed_m_s", "speed (m/s)", "+.4f"),
        ("heading_change_deg", "heading (deg)", "+.1f"),
    ):
        q = r[key]
        rows.append(
            f"  {label:<19} p10 {_num(q['p10'], fmt)}  median {_num(q['median'], fmt)}  "
            f"p90 {_num(q['p90'], fmt)}"
        )
    walk = r.get("walk") or {}
    if walk.get("passed") is not None:
        q = walk["airborne_share"]
        rows.append(
            f"  walk check          {walk['passed']}/{r['trials']} pass; both feet off "
            f"p10 {100 * q['p10']:.2f} %  median {100 * q['median']:.2f} %  "
            f"p90 {100 * q['p90']:.2f} % of the time (bar: 2 %)"
        )
    if "balance" in r:
        b = r["balance"]
        rows.append(
            f"  balance (gyro)      gains {b['knee']:g}/{b['ankle_pitch']:g}/{b['hip_roll']:g}/"
            f"{b['ankle_roll']:g} (knee/ankle pitch/hip roll/ankle roll), filter "
            f"{b['filter']:g}, limit {b['limit_ticks']} ticks"
        )
    if r["sensitivity"]:
        rows.append("  sensitivity (one at a time; first value that falls below / above nominal)")
    for name, s in r["sensitivity"].items():
        rows.append(
            f"    {name:<20} nominal {s['nominal']:g}: "
            f"below {_num(s['falls_below'], 'g')}, above {_num(s['falls_above'], 'g')}"
        )
    return "\n".join(rows)


COMMANDS = (robustness,)
