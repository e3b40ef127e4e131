"""The only loop: stages x generations, evaluation, checkpoints, logs and best gaits.

A run directory holds ``config.json`` (the resolved config), ``metrics.jsonl`` (one row
per generation), ``checkpoints/`` (atomic, every generation), ``best_stage<k>.json`` and
``best.json`` (gait files). Generation g of stage s draws only from
``default_rng([seed, s, g])`` and evaluation is deterministic, so a run resumed from any
checkpoint ends exactly where the uninterrupted run would have.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from evogait.atomic import atomic_write_json, atomic_write_text
from evogait.evaluate import EvalSpec, make_evaluator
from evogait.evolve import ga
from evogait.evolve.checkpoint import (
    CheckpointError,
    find_latest,
    load_checkpoint,
    save_checkpoint,
)
from evogait.evolve.config import ConfigError, RunConfig, parse_config
from evogait.gait import Gait, GaitFileError, gait_to_dict, load_gait, original_gait


class RunDirError(ValueError):
    """A run directory that cannot be used as asked; one-line message."""


ProgressFn = Callable[[dict], None]


def create_run(cfg: RunConfig, run_dir: Path) -> Path:
    """Make a new run directory with its config.json; never reuses a non-empty one."""
    run_dir = Path(run_dir)
    if run_dir.exists() and (not run_dir.is_dir() or any(run_dir.iterdir())):
        raise RunDirError(
            f"{run_dir} already exists and is not empty; resume it with "
            f"'evogait resume {run_dir}' or choose another --out"
        )
    _template(cfg)  # fail before writing anything if the start gait is bad
    if cfg.init.source == "population":
        _load_population(Path(cfg.init.population or ""))
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(run_dir / "config.json", cfg.model_dump(mode="json"))
    return run_dir


def load_run_config(run_dir: Path) -> RunConfig:
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise RunDirError(f"{run_dir} is not an evogait run directory (no config.json)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError:
        raise RunDirError(f"{path}: corrupt config.json") from None
    # A run's config.json holds every field, so that a later evogait with other defaults
    # can never silently change how a resumed run evaluates.
    missing = sorted(set(RunConfig.model_fields) - set(data)) if isinstance(data, dict) else []
    if missing:
        raise RunDirError(
            f"{path}: written by an older evogait (no {', '.join(missing)}); "
            "resuming or re-simulating it here would not reproduce it"
        )
    try:
        return parse_config(data, str(path))
    except ConfigError as exc:
        raise RunDirError(str(exc)) from None


def _template(cfg: RunConfig) -> Gait:
    if cfg.init.gait == "original":
        return original_gait(seconds_per_phase=cfg.init.seconds_per_phase)
    try:
        return load_gait(cfg.init.gait)
    except GaitFileError as exc:
        raise ConfigError(f"init.gait: {exc}") from None


def _load_population(run_dir: Path) -> np.ndarray:
    """Final population of an earlier run (its latest checkpoint), best first."""
    latest = find_latest(run_dir)
    if latest is None:
        raise ConfigError(f"init.population: {run_dir} has no checkpoint to start from")
    state = load_checkpoint(latest)
    order = np.argsort(-np.nan_to_num(state["fitness"], nan=-np.inf), kind="stable")
    return state["population"][order]


def _initial(cfg: RunConfig, template: Gait) -> np.ndarray:
    rng = np.random.default_rng([cfg.seed, 0, 0])
    base = ga.genome_of(template, cfg.num_timestamps)
    if cfg.init.source != "population":
        return ga.initial_population(rng, cfg, base)
    earlier = _load_population(Path(cfg.init.population or ""))
    if earlier.shape[1:] != base.shape:
        raise ConfigError(f"init.population: genome shape {earlier.shape[1:]} != {base.shape}")
    if len(earlier) >= cfg.population_size:
        return earlier[: cfg.population_size]
    fill = ga.initial_population(rng, cfg, earlier[0])[: cfg.population_size - len(earlier)]
    return np.concatenate([earlier, fill])


def _best_gait_doc(cfg, template, state, stage) -> dict:
    i = int(np.nanargmax(np.where(np.isfinite(state["fitness"]), state["fitness"], -np.inf)))
    gait = ga.gait_of(state["population"][i], template)
    meta = {
        "run": cfg.name,
        "seed": cfg.seed,
        "stage": stage + 1,
        "mass_kg": cfg.stages[stage].mass_kg,
        "generation": state["generation"],
        "metrics": state["metrics"][i],
    }
    return gait_to_dict(gait, name=f"{cfg.name}_stage{stage + 1}", meta=meta)


def _row(cfg, s, g, pop, fit, metrics, new_metrics, wall_s) -> dict:
    num_evals = len(new_metrics)
    steps = sum(m.get("sim_steps", 0) for m in new_metrics)
    finite = fit[np.isfinite(fit)]
    i = int(np.argmax(np.where(np.isfinite(fit), fit, -np.inf)))
    best = metrics[i]
    return {
        "stage": s + 1,
        "mass_kg": cfg.stages[s].mass_kg,
        "generation": g,
        "best_fitness": float(fit[i]) if np.isfinite(fit[i]) else None,
        "mean_fitness": float(finite.mean()) if finite.size else None,
        "worst_fitness": float(finite.min()) if finite.size else None,
        "best_distance_m": best["distance_m"],
        "best_dx_m": best["dx_m"],
        "best_abs_m": best["abs_m"],
        "best_fell": best["fell"],
        "num_fell": int(sum(m["fell"] for m in metrics)),
        "num_unstable": int(sum(m["unstable"] for m in metrics)),
        "diversity_ticks": ga.diversity(pop),
        "num_evals": num_evals,
        "evals_per_s": num_evals / wall_s if wall_s > 0 else None,
        "sim_steps_per_s": steps / wall_s if wall_s > 0 else None,
        "backend": cfg.backend,
        "workers": cfg.workers,
        "wall_s": wall_s,
    }


EXECUTION_KEYS = ("backend", "workers", "address")


def run_evolution(
    run_dir: Path, progress_fn: ProgressFn | None = None, execution: dict | None = None
) -> dict:
    """Run (or continue) the evolution in ``run_dir`` to its end.

    Args:
      run_dir: a directory made by ``create_run``.
      progress_fn: called with each generation's log row (plus done/total/eta_s).
      execution: overrides of where it runs ('backend', 'workers', 'address'); these
        never change the result.

    Returns:
      The last generation's log row plus 'best_path'.
    """
    run_dir = Path(run_dir)
    cfg = load_run_config(run_dir)
    if execution:
        unknown = set(execution) - set(EXECUTION_KEYS)
        if unknown:
            raise ValueError(f"not execution settings: {sorted(unknown)}")
        cfg = parse_config({**cfg.model_dump(mode="json"), **execution}, "execution settings")
    template = _template(cfg)
    latest = find_latest(run_dir)
    if latest is None:
        s, g, state = 0, 0, None
        history: list[dict] = []
        stage_bests: list[dict] = []
    else:
        state = load_checkpoint(latest)
        history, stage_bests = list(state["history"]), list(state["stage_bests"])
        s, g = state["stage"], state["generation"] + 1
        if g >= cfg.stages[s].generations:
            s, g = s + 1, 0
    # The log is rebuilt from the checkpoint, so a kill between the two writes is harmless.
    atomic_write_text(run_dir / "metrics.jsonl", "".join(json.dumps(r) + "\n" for r in history))
    _write_bests(run_dir, cfg, stage_bests)
    total = sum(st.generations for st in cfg.stages)
    done = sum(st.generations for st in cfg.stages[:s]) + g
    started = time.monotonic()
    gens_this_session = 0
    spec = EvalSpec.from_config(cfg, template)
    evaluator = make_evaluator(cfg.backend, cfg.workers, cfg.address)
    with evaluator as evaluate, open(run_dir / "metrics.jsonl", "a") as log:
        while s < len(cfg.stages):
            t0 = time.monotonic()
            rng = np.random.default_rng([cfg.seed, s, g])
            if g == 0:
                pop = _initial(cfg, template) if s == 0 else state["population"]
                fit = np.full(len(pop), np.nan)
                metrics: list[dict | None] = [None] * len(pop)
            else:
                keep = cfg.num_elites
                pop, fit = ga.next_generation(rng, state["population"], state["fitness"], cfg)
                if cfg.selection == "tournament":
                    order = ga.ops.elite_indices(state["fitness"], keep)
                    metrics = [state["metrics"][i] for i in order] + [None] * (len(pop) - keep)
                else:
                    metrics = [None] * len(pop)
                    fit[:] = np.nan  # group winners are re-evaluated (cheap, keeps it simple)
            todo = np.flatnonzero(np.isnan(fit))
            f, m = evaluate(spec, pop[todo], cfg.stages[s].mass_kg)
            fit[todo] = f
            for i, mi in zip(todo, m, strict=True):
                metrics[i] = mi
            row = _row(cfg, s, g, pop, fit, metrics, m, time.monotonic() - t0)
            row["worker_restarts"] = int(getattr(evaluate, "num_restarts", 0))
            history.append(row)
            state = {
                "stage": s,
                "generation": g,
                "population": pop,
                "fitness": fit,
                "metrics": metrics,
                "history": history,
                "stage_bests": stage_bests,
            }
            last_of_stage = g == cfg.stages[s].generations - 1
            if last_of_stage:
                stage_bests = stage_bests + [_best_gait_doc(cfg, template, state, s)]
                state["stage_bests"] = stage_bests
            save_checkpoint(run_dir, state)
            log.write(json.dumps(row) + "\n")
            log.flush()
            if last_of_stage:
                _write_bests(run_dir, cfg, stage_bests)
            done += 1
            gens_this_session += 1
            if progress_fn is not None:
                per_gen = (time.monotonic() - started) / gens_this_session
                progress_fn(
                    {
                        **row,
                        "done": done,
                        "total": total,
                        "eta_s": per_gen * (total - done),
                        "num_stages": len(cfg.stages),
                    }
                )
            s, g = (s + 1, 0) if last_of_stage else (s, g + 1)
    return {**history[-1], "best_path": str(run_dir / "best.json")}


def _write_bests(run_dir: Path, cfg: RunConfig, stage_bests: list[dict]) -> None:
    for k, doc in enumerate(stage_bests, start=1):
        atomic_write_json(run_dir / f"best_stage{k}.json", doc)
    if len(stage_bests) == len(cfg.stages):
        atomic_write_json(run_dir / "best.json", stage_bests[-1])


__all__ = ["CheckpointError", "RunDirError", "create_run", "load_run_config", "run_evolution"]
