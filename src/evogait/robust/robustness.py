"""How robust a gait is: survival, distance and speed over random physics, and a sweep.

``robustness`` plays one gait on K variants of a robot (``sampler.variants`` of key
(seed, 0, 0)) and on a one-at-a-time sweep of each parameter, every rollout through
``score.simulate_and_score``. Variants differ in their model, so each is its own
one-gait simulation; they run on a thread pool (MuJoCo's rollout leaves the GIL), and
results are gathered in trial order, so the thread count never changes a number. With
``backend="warp"`` all of them are one batch of MuJoCo Warp worlds (a GPU's use case:
thousands of variants at once). With ``balance`` on, every rollout closes the gyro
balance law around the simulated GS-12 (``balance.loop``; CPU only).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from evogait.balance.config import BalanceConfig
from evogait.checks import short_repr
from evogait.errors import InputError
from evogait.evaluate.config import MAX_WORKERS
from evogait.gait import Gait
from evogait.metrics import speed_m_s, walked_time
from evogait.robot.params import RobotParams
from evogait.robust.config import PARAMETERS, RandomiseConfig
from evogait.robust.sampler import apply, draws, nominal
from evogait.robust.stats import quantiles, wilson_interval
from evogait.score import Scored, score_batch, simulate_and_score
from evogait.sim.config import MAX_CYCLES, MAX_SIMULATED_S
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.walkcheck import check_of

MAX_TRIALS = 10_000
"""Most random variants one test plays."""
MAX_SWEEP_STEPS = 50
"""Most points per range in the sensitivity sweep."""
MAX_SEED = 2**63 - 1
"""A run config's largest seed (a TOML integer)."""
ProgressFn = Callable[[int, int, str], None]
"""progress_fn(done, total, what): called after each rollout."""


def outcome(
    gait: Gait, params: RobotParams, num_cycles: int, balance: BalanceConfig | None = None
) -> dict[str, Any]:
    """One rollout of ``gait`` on ``params``: survived, dx, speed, heading change.

    The speed is dx over the simulated time up to the fall (the whole run if it stood).
    With ``balance`` enabled the gyro balance law plays along (``balance.loop``).
    """
    sc = Scenario(robot=params, num_cycles=num_cycles)
    with Simulator(1) as sim:
        if balance is None or not balance.enabled:
            (scored,) = simulate_and_score(sim, [gait], sc)
        else:
            from evogait.balance.loop import run_balanced

            (scored,) = score_batch(run_balanced(sim, [gait], sc, balance), [gait], sc)
    return _outcome_of(scored)


def _outcome_of(scored: Scored) -> dict[str, Any]:
    m = scored.metrics
    walk = check_of(scored.traj, scored.z_fall_m)  # None on warp: no per-step record
    return {
        "survived": not (m["fell"] or m["unstable"]),
        "dx_m": m["dx_m"],
        "speed_m_s": speed_m_s(m),
        "heading_change_deg": m["heading_change_deg"],
        "time_s": walked_time(m),
        "airborne_share": None if walk is None else walk["airborne_share"],
        "walk_passes": None if walk is None else walk["passes"],
    }


def _walk_summary(nominal_out: dict[str, Any], trial_out: list[dict[str, Any]]) -> dict:
    """The walk check over the trials: how many pass, the share of time both feet are
    off the floor (p10/median/p90), and the nominal rollout's verdict; None without a
    per-step record (warp)."""
    if nominal_out["walk_passes"] is None:
        return {"passed": None, "pass_rate": None, "airborne_share": None, "nominal": None}
    passed = sum(bool(o["walk_passes"]) for o in trial_out)
    return {
        "passed": passed,
        "pass_rate": passed / len(trial_out),
        "airborne_share": quantiles([o["airborne_share"] for o in trial_out]),
        "nominal": {k: nominal_out[k] for k in ("airborne_share", "walk_passes")},
    }


def _check_cycles(gait: Gait, num_cycles: int) -> None:
    """Refuse (one line) a cycle count outside 1..MAX_CYCLES or longer than MAX_SIMULATED_S."""
    if isinstance(num_cycles, bool) or not isinstance(num_cycles, int) or num_cycles < 1:
        raise InputError(f"`num_cycles` must be a positive integer, got {short_repr(num_cycles)}")
    if num_cycles > MAX_CYCLES:  # a run config's bound; also before a float overflows
        raise InputError(f"`num_cycles` must be 1..{MAX_CYCLES}, got {short_repr(num_cycles)}")
    total_s = num_cycles * gait.period_s
    if total_s > MAX_SIMULATED_S:
        raise InputError(
            f"`num_cycles` {num_cycles} of {gait.period_s:.6g} s is {total_s:.6g} s of "
            f"simulation; at most {MAX_SIMULATED_S:g} s"
        )


def _sweep_values(name: str, ranges: RandomiseConfig, steps: int) -> list[Any]:
    spec = getattr(ranges, name)
    if name == "compliance_slope":
        return sorted(spec)
    lo, hi = spec
    return [lo] if lo == hi else [float(v) for v in np.linspace(lo, hi, steps)]


def _falls_at(values: list[Any], fell: list[bool], centre: Any) -> dict[str, Any]:
    """First value that fell going down (up) from the nominal value, or None."""
    below = [v for v, f in zip(values, fell, strict=True) if f and v <= centre]
    above = [v for v, f in zip(values, fell, strict=True) if f and v >= centre]
    return {"falls_below": max(below, default=None), "falls_above": min(above, default=None)}


def robustness(
    gait: Gait,
    trials: int,
    base: RobotParams,
    ranges: RandomiseConfig | None = None,
    seed: int = 0,
    *,
    num_cycles: int = 5,
    sensitivity_steps: int = 5,
    num_workers: int | None = None,
    progress_fn: ProgressFn | None = None,
    backend: str = "threads",
    balance: BalanceConfig | None = None,
) -> dict[str, Any]:
    """Play ``gait`` on ``trials`` random variants of ``base`` and on a one-at-a-time sweep.

    Args:
      gait: the gait (of ``base``'s robot).
      trials: number of random variants, 1..MAX_TRIALS.
      base: the nominal robot (mass, servo, floor).
      ranges: what each parameter may take (None: the defaults).
      seed: root seed; the variants are ``sampler.variants((seed, 0, 0), trials, ...)``.
      num_cycles: gait cycles per rollout.
      sensitivity_steps: points per range in the sweep (0: no sweep).
      num_workers: threads, 1..MAX_WORKERS (None: one per CPU core); never changes a
        result.
      progress_fn: told after each rollout (on warp: once, when the batch is done).
      backend: "threads" (CPU MuJoCo) or "warp" (every rollout of the test as one batch
        of MuJoCo Warp worlds: close to, not the same as, the CPU numbers).
      balance: the gyro balance law every rollout plays with (None or not enabled:
        none, the open-loop test; threads only).

    Returns:
      A JSON-ready dict: 'trials', 'survived', 'success_rate', 'success_ci95' (Wilson),
      'dx_m', 'speed_m_s' and 'heading_change_deg' (each p10/median/p90), 'nominal'
      (the rollout on ``base``), 'walk' (the walk check, ``evogait.walkcheck``, over the
      trials: 'passed', 'pass_rate', 'airborne_share' p10/median/p90, the nominal
      rollout's; None values on warp, which keeps no per-step record), 'ranges',
      'sensitivity' (per parameter: 'values',
      'fell', 'dx_m', 'falls_below', 'falls_above': the first value either side of the
      nominal one at which the gait falls, or None) and 'per_trial' (values + outcome);
      with balance on, 'balance' (its settings).
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or not 1 <= trials <= MAX_TRIALS:
        raise InputError(f"`trials` must be 1..{MAX_TRIALS}, got {short_repr(trials)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise InputError(f"`seed` must be a non-negative integer <= 2^63-1, got {short_repr(seed)}")
    steps_ok = isinstance(sensitivity_steps, int) and not isinstance(sensitivity_steps, bool)
    if not steps_ok or not 0 <= sensitivity_steps <= MAX_SWEEP_STEPS:
        raise InputError(
            f"`sensitivity_steps` must be 0..{MAX_SWEEP_STEPS}, got {short_repr(sensitivity_steps)}"
        )
    workers_ok = isinstance(num_workers, int) and not isinstance(num_workers, bool)
    if num_workers is not None and not (workers_ok and 1 <= num_workers <= MAX_WORKERS):
        raise InputError(
            f"`num_workers` must be 1..{MAX_WORKERS} or None, got {short_repr(num_workers)}"
        )
    _check_cycles(gait, num_cycles)
    ranges = ranges or RandomiseConfig()
    trial_values = draws((seed, 0, 0), trials, ranges)
    centre = nominal(base)
    sweep = {n: _sweep_values(n, ranges, sensitivity_steps) for n in PARAMETERS}
    if sensitivity_steps == 0:
        sweep = {}
    # Every rollout of the test: nominal, the trials, then the sweep, each a RobotParams.
    jobs = [("nominal", base)] + [
        (f"trial {t}", apply(base, v)) for t, v in enumerate(trial_values)
    ]
    jobs += [(f"{n} = {v:g}", apply(base, {n: v})) for n, vals in sweep.items() for v in vals]
    if backend not in ("threads", "warp"):
        raise InputError(f"`backend` must be threads or warp, got {backend!r}")
    balanced = balance is not None and balance.enabled
    if balanced and backend == "warp":
        raise InputError("balance runs on the CPU only (the threads backend), not on warp")
    if backend == "warp":
        results = _run_warp(gait, jobs, num_cycles, num_workers, progress_fn)
    else:
        results = _run_all(gait, jobs, num_cycles, num_workers, progress_fn, balance)
    nominal_out, trial_out = results[0], results[1 : 1 + trials]
    rest = iter(results[1 + trials :])
    sensitivity = {}
    for name, vals in sweep.items():
        outs = [next(rest) for _ in vals]
        fell = [not o["survived"] for o in outs]
        sensitivity[name] = {
            "nominal": centre[name],
            "values": vals,
            "fell": fell,
            "dx_m": [o["dx_m"] for o in outs],
            **_falls_at(vals, fell, centre[name]),
        }
    survived = sum(o["survived"] for o in trial_out)
    extra = {"balance": balance.model_dump(mode="json")} if balanced else {}
    return {
        "trials": trials,
        "seed": seed,
        "num_cycles": num_cycles,
        "mass_kg": base.mass_kg,
        "survived": survived,
        "success_rate": survived / trials,
        "success_ci95": list(wilson_interval(survived, trials)),
        **{key: quantiles([o[key] for o in trial_out]) for key in _QUANTILE_KEYS},
        "nominal": nominal_out,
        "walk": _walk_summary(nominal_out, trial_out),
        "ranges": ranges.model_dump(mode="json"),
        "sensitivity": sensitivity,
        "per_trial": [{**v, **o} for v, o in zip(trial_values, trial_out, strict=True)],
        **extra,
    }


_QUANTILE_KEYS = ("dx_m", "speed_m_s", "heading_change_deg")


def _run_all(
    gait: Gait,
    jobs: list[tuple[str, RobotParams]],
    num_cycles: int,
    num_workers: int | None,
    progress_fn: ProgressFn | None,
    balance: BalanceConfig | None = None,
) -> list[dict[str, Any]]:
    """``outcome`` of each (label, robot) job, in order, on ``num_workers`` threads."""
    out = []
    with ThreadPoolExecutor(max_workers=num_workers) as pool:
        results = pool.map(lambda job: outcome(gait, job[1], num_cycles, balance), jobs)
        for (label, _), result in zip(jobs, results, strict=True):
            out.append(result)
            if progress_fn is not None:
                progress_fn(len(out), len(jobs), label)
    return out


def _run_warp(
    gait: Gait,
    jobs: list[tuple[str, RobotParams]],
    num_cycles: int,
    num_workers: int | None,
    progress_fn: ProgressFn | None,
) -> list[dict[str, Any]]:
    """``outcome`` of each job, all of them one batch of Warp worlds (``num_workers``
    unused)."""
    from evogait.evaluate.warp import check_available

    check_available()
    from evogait.sim.warp_rollout import WarpSimulator

    robots = [params for _, params in jobs]
    sc = Scenario(robot=robots[0], num_cycles=num_cycles)
    trajs = WarpSimulator().run_variants([gait], sc, robots)
    out = []
    for robot, (traj,) in zip(robots, trajs, strict=True):
        (scored,) = score_batch([traj], [gait], replace(sc, robot=robot))
        out.append(_outcome_of(scored))
    if progress_fn is not None:
        progress_fn(len(jobs), len(jobs), jobs[-1][0])
    return out
