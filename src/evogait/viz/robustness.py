"""The report's robustness section: the run's gaits on randomised physics.

The start gait and every finished stage's best (``best_stage<k>.json``), each at its
stage's mass on the run's robot, played on N random variants drawn from the run's
``[randomise]`` ranges (the defaults if its config has none) and the run's seed, through
``robust.robustness``, so the numbers equal an ``evogait robustness`` of the same gait.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from evogait.errors import InputError
from evogait.evolve.config import RunConfig
from evogait.robot.params import RobotParams
from evogait.robust import PARAMETERS, RandomiseConfig, robustness
from evogait.viz.page import ProgressFn, step
from evogait.viz.rundata import GaitEntry, RunData, original_entry

MAX_REPORT_TRIALS = 1000
"""Most random variants per gait a report plays (each is one rollout)."""
TASK = "robustness"
"""Progress task name."""
COLUMNS = (
    ("survived", "survived"),
    ("success_rate", "survival (95 % CI)"),
    ("dx_p10", "dx p10 (m)"),
    ("dx_median", "dx median (m)"),
    ("dx_p90", "dx p90 (m)"),
    ("speed_median", "speed median (m/s)"),
    ("nominal_dx", "nominal dx (m)"),
)
"""Table columns: data-key, header."""


@dataclass(frozen=True)
class RobustnessResult:
    """One gait of the section and what ``robustness`` returned for it."""

    entry: GaitEntry
    base: RobotParams
    """The nominal robot the variants vary (the run's robot at the entry's mass)."""
    result: dict
    """``robust.robustness(entry.gait, trials, base, ranges, seed, ...)``."""


def check_trials(trials: int) -> int:
    """``trials`` if it is 0 (off) .. MAX_REPORT_TRIALS; else InputError (one line)."""
    if (
        isinstance(trials, bool)
        or not isinstance(trials, int)
        or not 0 <= trials <= MAX_REPORT_TRIALS
    ):
        raise InputError(
            f"`robustness_trials` must be 0..{MAX_REPORT_TRIALS} (0: no robustness "
            f"section), got {trials!r}"
        )
    return trials


def run_ranges(run: RunData) -> tuple[RandomiseConfig, bool]:
    """The ranges to test with, and whether they are the run's own.

    A run that evaluated on random variants (``robust.trials`` > 0) is tested on its own
    ``[randomise]`` ranges; any other run on the defaults ``RandomiseConfig()`` (its
    section, if any, decided nothing).
    """
    cfg = run.config
    if cfg.robust.trials > 0:
        return cfg.randomise, True
    return RandomiseConfig(), False


def robustness_entries(run: RunData) -> list[GaitEntry]:
    """The start gait and every finished stage's best, each at its stage's mass.

    Grouped per stage (original, then that stage's best); the original is played once
    per distinct mass. With no finished stage: the original at stage 1's mass.
    """
    bests = [b for b in run.bests if b.source == f"best_stage{b.stage}.json"]
    out: list[GaitEntry] = []
    seen: set[float] = set()
    for b in bests or [None]:
        mass = run.config.stages[0].mass_kg if b is None else b.mass_kg
        if mass not in seen:
            seen.add(mass)
            out.append(original_entry(run, mass))
        if b is not None:
            out.append(b)
    return out


def base_robot(config: RunConfig, mass_kg: float) -> RobotParams:
    """The nominal robot of a run at ``mass_kg``: what its evaluation plays gaits on."""
    from evogait.evolve.problem import run_eval_spec

    return run_eval_spec(config).scenario(mass_kg).robot


def run_robustness(
    run: RunData,
    trials: int,
    ranges: RandomiseConfig | None = None,
    progress_fn: ProgressFn | None = None,
    num_workers: int | None = None,
) -> list[RobustnessResult]:
    """``robustness`` of every ``robustness_entries`` gait: ``trials`` variants each.

    Args:
      run: the run (its robot, cycles, physics step, seed and ``[randomise]`` ranges).
      trials: random variants per gait, 1..MAX_REPORT_TRIALS.
      ranges: the variants' ranges (None: ``run_ranges(run)``).
      progress_fn: progress_fn('robustness', done, total) after each rollout.
      num_workers: simulation threads (None: one per core); never changes a result.

    Returns:
      One RobustnessResult per entry, in order (no sensitivity sweep).
    """
    check_trials(trials)  # and robustness() refuses 0
    if ranges is None:
        ranges, _ = run_ranges(run)
    entries = robustness_entries(run)
    per_gait = trials + 1  # robustness() also plays the nominal robot
    total = per_gait * len(entries)
    step(progress_fn, TASK, 0, total)
    out = []
    for k, e in enumerate(entries):
        base = base_robot(run.config, e.mass_kg)

        def told(done: int, _total: int, _what: str, offset: int = k * per_gait) -> None:
            step(progress_fn, TASK, offset + done, total)

        result = robustness(
            e.gait,
            trials,
            base,
            ranges,
            run.config.seed,
            num_cycles=run.config.simulation.num_cycles,
            sensitivity_steps=0,
            num_workers=num_workers,
            progress_fn=told,
        )
        out.append(RobustnessResult(e, base, result))
    return out


def _fmt(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def cells(result: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(data-key, text) of each ``COLUMNS`` cell for one ``robustness`` result."""
    lo, hi = result["success_ci95"]
    dx, speed = result["dx_m"], result["speed_m_s"]
    return [
        ("survived", f"{result['survived']}/{result['trials']}"),
        ("success_rate", f"{result['success_rate']:.0%} ({lo:.0%}-{hi:.0%})"),
        ("dx_p10", _fmt(dx["p10"], "+.3f")),
        ("dx_median", _fmt(dx["median"], "+.3f")),
        ("dx_p90", _fmt(dx["p90"], "+.3f")),
        ("speed_median", _fmt(speed["median"], "+.4f")),
        ("nominal_dx", _fmt(result["nominal"]["dx_m"], "+.3f")),
    ]


def table_html(results: Sequence[RobustnessResult], caption: str) -> str:
    """The section's table: one row per gait, cells carrying ``data-key``."""
    head = "".join(f"<th>{html.escape(h)}</th>" for _, h in COLUMNS)
    body = []
    for r in results:
        row = "".join(f'<td data-key="{k}">{html.escape(text)}</td>' for k, text in cells(r.result))
        cls = "original" if r.entry.kind == "original" else "evolved"
        body.append(
            f'<tr class="{cls}"><th scope="row">{html.escape(r.entry.label)}</th>{row}</tr>'
        )
    return (
        f"<table><caption>{html.escape(caption)}</caption><thead><tr><th>gait</th>{head}"
        f"</tr></thead><tbody>{''.join(body)}</tbody></table>"
    )


def describe_ranges(ranges: RandomiseConfig) -> str:
    """One line: every range, e.g. 'mass_scale 0.9-1.1, ..., compliance_slope {16, 32}'."""
    parts = []
    for name in PARAMETERS:
        spec = getattr(ranges, name)
        if name == "compliance_slope":
            parts.append(f"{name} {{{', '.join(map(str, spec))}}}")
        else:
            parts.append(f"{name} {spec[0]:g}-{spec[1]:g}")
    return ", ".join(parts)


def section_data(results: Sequence[RobustnessResult], ranges: RandomiseConfig) -> dict:
    """data.json's 'robustness': the ranges and, per gait, its entry and full result."""
    return {
        "ranges": ranges.model_dump(mode="json"),
        "gaits": [
            {
                "label": r.entry.label,
                "kind": r.entry.kind,
                "stage": r.entry.stage,
                "mass_kg": r.entry.mass_kg,
                "source": r.entry.source,
                **r.result,
            }
            for r in results
        ],
    }


def plot_input(results: Sequence[RobustnessResult]) -> list[dict]:
    """plots.plot_robustness input: label, kind, survival, its interval, per-trial dx."""
    return [
        {
            "label": r.entry.label,
            "kind": r.entry.kind,
            "success_rate": r.result["success_rate"],
            "success_ci95": tuple(r.result["success_ci95"]),
            "dx_m": [t["dx_m"] for t in r.result["per_trial"]],
            "survived": [t["survived"] for t in r.result["per_trial"]],
        }
        for r in results
    ]


__all__ = [
    "COLUMNS",
    "MAX_REPORT_TRIALS",
    "RobustnessResult",
    "base_robot",
    "cells",
    "check_trials",
    "robustness_entries",
    "run_ranges",
    "run_robustness",
    "section_data",
    "table_html",
]
