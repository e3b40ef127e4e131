"""The only loop: stages x generations, evaluation, checkpoints, logs and best gaits.

A run directory (``evolve.rundir``) holds ``config.json`` (the resolved config),
``metrics.jsonl`` (one row per generation, append-only), ``checkpoints/`` (verified
data files, every generation), ``best_stage<k>.json`` and ``best.json`` (gait files).
Generation g of stage s draws only from ``default_rng([seed, s, g])`` and evaluation is
deterministic, so a run resumed from any checkpoint ends exactly where the uninterrupted
run would have.

Robust evaluation (``robust.trials`` K > 0) plays generation g of stage s on the K
variants of key (seed, s, g); since those change every generation, the elites are
evaluated again with the children, so every member of a generation is scored on the
same variants. The log then counts K rollouts per individual ('evaluations',
'evals_per_s'). Stage bests keep the robust metrics they were selected by; reports
re-simulate them on the nominal robot.

With ``search.keep_start`` (every strategy), each stage's start gait is evaluated beside
the generation (the same task and variants; it counts in that row's 'num_evals'): once,
at the stage's generation 0, in a nominal run; again at every generation in a robust
run, whose variants change every generation (as the elites are, so that it is compared
with the generation on the generation's variants, not on a luckier or harder draw). The
first stage's is the start gait itself (``search.init`` source 'gait'; its genome,
sampled at ``num_timestamps``, is another gait), each later stage's the previous stage's
best, at the new mass. Its score is logged ('start_fitness' on the rows that score it),
kept in every checkpoint of the stage ('start', the latest score) and it stays the
stage's best, an elite outside the population that does not breed, while it scores
higher than every candidate: rows carry 'best_is_start' and their best_* fields are its,
and the stage's best gait file is the start gait. So a stage never ends below its start.
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from evogait.atomic import atomic_write_json
from evogait.evaluate import engine_of, make_evaluator
from evogait.evolve import make_strategy
from evogait.evolve.checkpoint import CheckpointError, latest_intact, save_checkpoint
from evogait.evolve.config import ConfigError, RunConfig, with_overrides
from evogait.evolve.generation import best_of, keeps_start, log_row
from evogait.evolve.problem import make_run_problem, run_eval_spec, start_gait
from evogait.evolve.problem import run_balance as spec_balance
from evogait.evolve.restore import check_checkpoint
from evogait.evolve.rundir import (
    EXECUTION_KEYS,
    RunDirError,
    RunLock,
    RunLog,
    has_results,
    load_run_config,
    make_run_dir,
    read_config,
    remove_stale_temps,
)
from evogait.evolve.state import GAState
from evogait.gait import Gait, GaitFileError, gait_from_dict, gait_to_dict
from evogait.sim.config import MAX_SIMULATED_S

ProgressFn = Callable[[dict], None]
WarnFn = Callable[[str], None]


def create_run(cfg: RunConfig, run_dir: Path, *, allow_pickle: bool = False) -> Path:
    """Make a new run directory (``rundir.make_run_dir``) once its inputs are checked:
    every file the config names is read and found consistent first (``check_inputs``),
    so a bad one is refused (ConfigError, one line) before the directory exists. A run
    is never made in the tree of another run directory (``outputs.run_dir_of``)."""
    from evogait.outputs import run_dir_of

    outer = run_dir_of(run_dir)
    if outer is not None:
        raise RunDirError(
            f"{run_dir} lies among the files of run directory {outer}; make the run beside it"
        )
    check_inputs(cfg, allow_pickle=allow_pickle)
    return make_run_dir(cfg, run_dir)


def check_inputs(cfg: RunConfig, *, allow_pickle: bool = False) -> Gait:
    """Read and check everything a run's config names, as generation 0 will use it.

    The start gait (``search.init.gait``) and the simulated time it asks for; the problem
    over it and the strategy; and the first generation itself, which reads the
    repertoire's seed gaits (``search.repertoire.seeds``, each encoded in the run's
    genome: one that drives servos the genome does not is refused) or an earlier run's
    population (``search.init.population``, of the run's genome shape).

    Args:
      cfg: the run's config.
      allow_pickle: let ``search.init.population`` read a legacy pickled checkpoint.

    Returns:
      The start gait. Raises ConfigError (one line naming the key) for a missing,
      unreadable, malformed or inconsistent file.
    """
    template = _template(cfg)  # fail before writing anything if the start gait is bad
    sim, period = cfg.simulation, cfg.search.period
    # A timed run plays duration_s (bounded by its own type); a run of cycles plays them
    # at the longest period its genomes can have.
    longest = max(template.period_s, period.max_s) if period.evolve else template.period_s
    seconds = sim.num_cycles * longest
    if sim.duration_s is None and seconds > MAX_SIMULATED_S:  # hours per evaluation
        what = "periods up to" if period.evolve else "the start gait's"
        raise ConfigError(
            f"simulation.num_cycles: {sim.num_cycles} cycles at {what} "
            f"{longest:.6g} s are {seconds:.6g} s of simulation per "
            f"evaluation; at most {MAX_SIMULATED_S:g} s"
        )
    search = cfg.search
    problem = make_run_problem(cfg, template)
    _initial(cfg, problem, make_strategy(search.strategy, search), allow_pickle)
    return template


def _template(cfg: RunConfig) -> Gait:
    try:
        return start_gait(cfg)
    except GaitFileError as exc:
        raise ConfigError(f"search.init.gait: {exc}") from None


def _load_population(run_dir: Path, allow_pickle: bool = False) -> np.ndarray:
    """Final population of an earlier run (its newest intact checkpoint), best first."""
    try:
        _, sha = read_config(run_dir)
        found = latest_intact(run_dir, sha, allow_pickle=allow_pickle, warn_fn=_warn)
    except (RunDirError, CheckpointError) as exc:
        raise ConfigError(f"search.init.population: {exc}") from None
    if found is None:
        raise ConfigError(f"search.init.population: {run_dir} has no checkpoint to start from")
    state = found[1]
    order = np.argsort(-np.nan_to_num(state["fitness"], nan=-np.inf), kind="stable")
    return state["population"][order]


def _initial(cfg: RunConfig, problem, strategy, allow_pickle: bool = False) -> np.ndarray:
    """Generation 0 of stage 1: drawn from default_rng([seed, 0, 0])."""
    rng = np.random.default_rng([cfg.seed, 0, 0])
    base = problem.encode(problem.template)
    if hasattr(strategy, "use_problem"):  # the repertoire encodes its seed gaits
        strategy.use_problem(problem)
    init, size = cfg.search.init, cfg.search.population_size
    if init.source != "population":
        return strategy.initial_population(rng, base)
    earlier = _load_population(Path(init.population or ""), allow_pickle)
    if earlier.shape[1:] != base.shape:
        raise ConfigError(
            f"search.init.population: genome shape {earlier.shape[1:]} != {base.shape}"
        )
    if len(earlier) >= size:
        return earlier[:size]
    fill = strategy.initial_population(rng, earlier[0])[: size - len(earlier)]
    return np.concatenate([earlier, fill])


def _warn(line: str) -> None:
    warnings.warn(line, stacklevel=3)


def _stage_start(cfg: RunConfig, template: Gait, stage_bests: list[dict], s: int) -> Gait | None:
    """The gait stage ``s`` starts from and evaluates once (``search.keep_start``), or None.

    Stage 1: the start gait of ``search.init`` source 'gait' (a population or a random
    start has none). Later stages: the previous stage's best, read back from its gait
    document as a resumed run reads it, so both evaluate the same gait.
    """
    if not keeps_start(cfg):
        return None
    if s == 0:
        return template if cfg.search.init.source == "gait" else None
    doc = json.loads(json.dumps(stage_bests[s - 1], allow_nan=False))
    return gait_from_dict(doc, f"stage {s} best")


def _score_start(evaluate, spec, gait: Gait, s: int, mass_kg: float) -> tuple[dict, dict]:
    """(start record, its metrics) of ``gait``: one evaluation with the generation's task
    (``spec``: its variants in a robust run), the gait given as it is."""
    fit, (metrics,) = evaluate(replace(spec, decode_fn=None), [gait], mass_kg)
    f = float(fit[0])
    return {"stage": s + 1, "fitness": f if np.isfinite(f) else None, "metrics": metrics}, metrics


def _best_gait_doc(cfg, problem, state: GAState, stage: int, generation: int,
                   start: dict | None = None, start_gait: Gait | None = None) -> dict:  # fmt: skip
    """The stage's best gait file: the fittest member, or the start gait when it won."""
    _, metrics, is_start = best_of(state, start)
    meta = {
        "run": cfg.name,
        "seed": cfg.seed,
        "stage": stage + 1,
        "mass_kg": cfg.stages[stage].mass_kg,
        "generation": generation,
        "metrics": metrics,
    }
    genome = state.population[state.best_index()]
    if is_start:
        meta["start_gait"] = True  # no candidate of the stage beat its start
        gait = start_gait
    else:
        gait = problem.decode(genome)
    balance_of = getattr(problem.decode, "balance_of", None)  # gains evolved with the gait
    if balance_of is not None and not is_start:
        meta["balance"] = balance_of(genome).model_dump(mode="json")
    elif spec_balance(cfg).enabled:  # the law it was evaluated with, so simulate replays it
        meta["balance"] = spec_balance(cfg).model_dump(mode="json")
    return gait_to_dict(gait, name=f"{cfg.name}_stage{stage + 1}", meta=meta)


def run_evolution(
    run_dir: Path,
    progress_fn: ProgressFn | None = None,
    execution: dict | None = None,
    *,
    allow_pickle: bool = False,
    warn_fn: WarnFn | None = None,
    tensorboard: bool | None = None,
) -> dict:
    """Run (or continue) the evolution in ``run_dir`` to its end.

    Args:
      run_dir: a directory made by ``create_run``.
      progress_fn: called with each generation's log row (plus done/total/eta_s).
      execution: overrides of where it runs ('backend', 'workers', 'address'); these
        never change the result.
      allow_pickle: also resume from a legacy pickle checkpoint (trusted files only).
      warn_fn: told (one line each) of damaged checkpoints passed over and files left
        alone; default: ``warnings.warn``.
      tensorboard: also write TensorBoard events (``evolve.tensorboard_log``); None: as
        the config's ``[logging] tensorboard`` says. Never changes a result.

    Returns:
      The last generation's log row plus 'best_path'.
    """
    run_dir = Path(run_dir)
    warn = warn_fn or _warn
    cfg, sha = read_config(run_dir)
    if execution:
        unknown = set(execution) - set(EXECUTION_KEYS)
        if unknown:
            raise ValueError(f"not execution settings: {sorted(unknown)}")
        # Library messages name a parameter as `name` (the CLI shows its flag).
        flags = {key: f"`{key}`" for key in execution}
        cfg = with_overrides(cfg, execution, "execution settings", flags)
    template = _template(cfg)
    with RunLock(run_dir):
        remove_stale_temps(run_dir)
        log = RunLog(run_dir)
        found = latest_intact(run_dir, sha, allow_pickle=allow_pickle, warn_fn=warn)
        if found is None:
            held = has_results(run_dir, log)
            if held:
                raise RunDirError(
                    f"{run_dir} holds results ({', '.join(held)}) but no checkpoint to "
                    "continue from; not starting it again over them (nothing was changed)"
                )
            s, g, state = 0, 0, None
            history: list[dict] = []
            stage_bests: list[dict] = []
        else:
            path, state = found
            check_checkpoint(state, cfg, template, str(path))
            _check_engine(state, cfg, run_dir)
            history, stage_bests = list(state["history"]), list(state["stage_bests"])
            # Rows the log lacks (a kill between checkpoint and log, a deleted log).
            log.append(log.check_against(history, str(path)))
            s, g = state["stage"], state["generation"] + 1
            if g >= cfg.stages[s].generations:
                s, g = s + 1, 0
                _write_front(run_dir, cfg, template, state)  # a kill may have cut it
        _write_bests(run_dir, cfg, stage_bests, warn)
        events = None
        if cfg.logging.tensorboard if tensorboard is None else tensorboard:
            from evogait.evolve.tensorboard_log import TensorBoardLog

            events = TensorBoardLog(run_dir, [st.generations for st in cfg.stages])
            # What the log holds and the events lack (a kill between them, logging
            # switched on at a resume): the log is the reference.
            events.rows([log.rows[k] for k in sorted(log.rows)])
            events.stage_bests(stage_bests)
        try:
            _loop(run_dir, cfg, sha, template, log, s, g, state, history, stage_bests,
                  progress_fn, allow_pickle, events)  # fmt: skip
        finally:
            if events is not None:
                events.close()
    best = run_dir / "best.json"
    if not best.is_file():
        raise RunDirError(f"{run_dir}: finished, but best.json could not be written")
    return {**log.rows[max(log.rows)], "best_path": str(best)}


def _check_engine(state: dict, cfg: RunConfig, run_dir: Path) -> None:
    """Refuse to continue a run on another physics engine than the one it ran on (the
    CPU backends and warp give different results; within one engine any backend goes)."""
    rows = state["history"]
    if not rows or "backend" not in rows[-1]:
        return
    was, now = rows[-1]["backend"], cfg.evaluation.backend
    if engine_of(was) != engine_of(now):
        raise RunDirError(
            f"{run_dir} was evaluated on {engine_of(was)} (backend {was}); resuming it on "
            f"{engine_of(now)} (backend {now}) would mix results of different physics: "
            f"resume it with backend {was}" + ("" if was == "warp" else " or another CPU backend")
        )


def _loop(run_dir, cfg, sha, template, log, s, g, state, history, stage_bests,
          progress_fn, allow_pickle, events=None) -> None:  # fmt: skip
    """Ask, evaluate, tell, save, log: one generation per turn until the last stage ends."""
    total = sum(st.generations for st in cfg.stages)
    done = sum(st.generations for st in cfg.stages[:s]) + g
    started = time.monotonic()
    gens_this_session = 0
    search = cfg.search
    problem = make_run_problem(cfg, template)
    strategy = make_strategy(search.strategy, search)
    spec = run_eval_spec(cfg, problem)
    ga_state = None if state is None else strategy.state_class.from_dict(state)
    # A resumed stage's start: its latest score is in the checkpoint (a robust run redraws it).
    start = None if state is None or g == 0 else state.get("start")
    start_gait = None if g == 0 else _stage_start(cfg, template, stage_bests, s)
    ev = cfg.evaluation
    evaluator = make_evaluator(ev.backend, ev.workers, ev.address, ev.device)
    with evaluator as evaluate:
        while s < len(cfg.stages):
            t0 = time.monotonic()
            if g == 0:  # a stage starts from the previous stage's final population
                if s == 0:
                    ga_state = strategy.init(_initial(cfg, problem, strategy, allow_pickle))
                else:
                    ga_state = strategy.init(ga_state.population, ga_state.fitness)
            genomes, ga_state = strategy.ask(np.random.default_rng([cfg.seed, s, g]), ga_state)
            if cfg.robust.trials:
                # This generation's variants are new: the elites' scores are of others.
                ga_state = _all_pending(ga_state)
                genomes = ga_state.population
            gen_spec = replace(spec, variant_key=(cfg.seed, s, g))
            fit, metrics = evaluate(gen_spec, genomes, cfg.stages[s].mass_kg)
            ga_state = strategy.tell(genomes, fit, metrics, ga_state)
            if g == 0:  # the stage's start gait, scored with the generation's task
                start_gait = _stage_start(cfg, template, stage_bests, s)
                start = None
            # A robust run scores it again on every generation's variants, as the elites.
            if start_gait is not None and (g == 0 or cfg.robust.trials):
                start, start_metrics = _score_start(
                    evaluate, gen_spec, start_gait, s, cfg.stages[s].mass_kg
                )
                metrics = [*metrics, start_metrics]
            row = log_row(cfg, s, g, ga_state, strategy.diversity(ga_state), metrics,
                       time.monotonic() - t0, start)  # fmt: skip
            row["worker_restarts"] = int(getattr(evaluate, "num_restarts", 0))
            history.append(row)
            last_of_stage = g == cfg.stages[s].generations - 1
            if last_of_stage:
                doc = _best_gait_doc(cfg, problem, ga_state, s, g, start, start_gait)
                stage_bests = stage_bests + [doc]
            checkpoint = {"stage": s, "generation": g, **ga_state.as_dict(), "start": start,
                          "history": history, "stage_bests": stage_bests}  # fmt: skip
            save_checkpoint(run_dir, checkpoint, sha)
            log.append([row])
            if last_of_stage:
                _write_bests(run_dir, cfg, stage_bests)
                if hasattr(strategy, "front_document"):  # NSGA-II: the stage's Pareto front
                    doc = strategy.front_document(cfg, problem, ga_state, s, g)
                    atomic_write_json(run_dir / f"front_stage{s + 1}.json", doc)
            if events is not None:  # after the log: the events never lead it
                events.rows([row])
                if last_of_stage:
                    events.stage_bests(stage_bests)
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


def _write_front(run_dir: Path, cfg: RunConfig, template: Gait, state: dict) -> None:
    """The Pareto front file of the stage a checkpoint ends, if its strategy writes one
    and the file is missing (a kill between the checkpoint and the file)."""
    strategy = make_strategy(cfg.search.strategy, cfg.search)
    path = run_dir / f"front_stage{state['stage'] + 1}.json"
    if not hasattr(strategy, "front_document") or path.is_file():
        return
    told = strategy.state_class.from_dict(state)
    problem = make_run_problem(cfg, template)
    doc = strategy.front_document(cfg, problem, told, state["stage"], state["generation"])
    atomic_write_json(path, doc)


def _all_pending(state: GAState) -> GAState:
    """``state`` with every member to be evaluated (elites too), in population order."""
    n = len(state.population)
    return replace(state, fitness=np.full(n, np.nan), metrics=(None,) * n)


def _write_bests(
    run_dir: Path, cfg: RunConfig, stage_bests: list[dict], warn_fn: WarnFn | None = None
) -> None:
    """Write the stage bests a checkpoint holds; a differing file on disk is left alone."""
    names = [f"best_stage{k}.json" for k in range(1, len(stage_bests) + 1)]
    docs = list(stage_bests)
    if len(stage_bests) == len(cfg.stages):
        names.append("best.json")
        docs.append(stage_bests[-1])
    for name, doc in zip(names, docs, strict=True):
        path = run_dir / name
        if path.is_file():
            try:
                same = json.loads(path.read_bytes()) == json.loads(json.dumps(doc))
            except (ValueError, RecursionError):
                same = False
            if not same and warn_fn is not None:
                warn_fn(f"{path}: differs from the checkpoint's stage best; left as it is")
            continue
        atomic_write_json(path, doc)


__all__ = [
    "CheckpointError",
    "RunDirError",
    "create_run",
    "load_run_config",
    "run_evolution",
]
