"""A generation's record: its ``metrics.jsonl`` row and the stage best it names.

The row (``log_row``) carries the generation's fitness, the best's metrics, falls,
diversity and throughput; the best (``best_of``) is the fittest member, or the stage's
start gait when the run keeps it (``keeps_start``, ``search.keep_start``) and it scored
higher. The runner logs these rows, and a checkpoint's check (``restore``) recomputes
the last one from the checkpoint's arrays.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from evogait.evolve.config import RunConfig
    from evogait.evolve.state import GAState


def keeps_start(cfg: RunConfig) -> bool:
    """Whether the run scores and keeps its stages' start gaits (``search.keep_start``).
    A repertoire never does: its generation 0 adds the start gait to the archive, and its
    objective is not the [fitness] a start gait is scored by."""
    return cfg.search.keep_start and cfg.search.strategy != "repertoire"


def best_of(state: GAState, start: dict | None) -> tuple[float, dict, bool]:
    """(fitness, metrics, is the start) of the stage's best: the fittest member, or the
    start gait when it scored higher (ties go to the member).

    Args:
      state: the told state of a generation.
      start: the stage's start record (``search.keep_start``), or None.

    Returns:
      (fitness, metrics, whether it is the start gait).
    """
    i = state.best_index()
    fit = float(state.fitness[i])
    won = start is not None and start["fitness"] is not None
    if won and np.isfinite(fit) and fit >= start["fitness"]:
        won = False
    if won:
        return start["fitness"], start["metrics"], True
    return fit, state.metrics[i], False


def log_row(cfg, s, g, state: GAState, diversity: float, new_metrics, wall_s,
            start: dict | None = None) -> dict:  # fmt: skip
    """The generation's row of ``metrics.jsonl``.

    Args:
      cfg: the run's config.
      s: the stage (0-based; the row says s + 1).
      g: the generation.
      state: the told state of the generation.
      diversity: the strategy's diversity of the population, ticks.
      new_metrics: the metrics of the evaluations the generation ran.
      wall_s: the generation's wall time.
      start: the stage's start record (``search.keep_start``), or None.

    Returns:
      The row, the JSON a run appends.
    """
    num_evals = len(new_metrics)  # individuals
    trials = cfg.robust.trials
    evaluations = num_evals * max(trials, 1)  # rollouts: K per individual
    steps = sum(m.get("sim_steps", 0) for m in new_metrics)
    fit, metrics = state.fitness, state.metrics
    finite = fit[np.isfinite(fit)]
    best_fit, best, is_start = best_of(state, start)
    # Only keep_start runs carry these, so other runs' rows stay as they were.
    kept = {} if start is None else {"best_is_start": is_start}
    if start is not None and (g == 0 or trials):  # a robust run scores it every generation
        kept["start_fitness"] = start["fitness"]
    return {
        "stage": s + 1,
        "mass_kg": cfg.stages[s].mass_kg,
        "generation": g,
        "best_fitness": best_fit if np.isfinite(best_fit) else None,
        "mean_fitness": float(finite.mean()) if finite.size else None,
        "worst_fitness": float(finite.min()) if finite.size else None,
        "best_distance_m": best["distance_m"],
        "best_dx_m": best["dx_m"],
        "best_abs_m": best["abs_m"],
        "best_fell": best["fell"],
        "num_fell": int(sum(m["fell"] for m in metrics)),
        "num_unstable": int(sum(m["unstable"] for m in metrics)),
        "diversity_ticks": diversity,
        "num_evals": num_evals,
        **kept,
        # The repertoire's archive: cells filled, coverage, QD score, best cell.
        **(state.row_fields() if hasattr(state, "row_fields") else {}),
        # Only robust runs carry these, so a nominal run's rows stay as they were.
        **({"trials": trials, "evaluations": evaluations} if trials else {}),
        "evals_per_s": evaluations / wall_s if wall_s > 0 else None,
        "sim_steps_per_s": steps / wall_s if wall_s > 0 else None,
        "backend": cfg.evaluation.backend,
        "workers": cfg.evaluation.workers,
        "wall_s": wall_s,
    }


__all__ = ["best_of", "keeps_start", "log_row"]
