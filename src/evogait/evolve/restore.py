"""Whether a checkpoint's state is one its run reached: one test for resume, report and front.

A checkpoint verifies its own digest, but whoever edits its arrays can recompute that.
What no edit can fake is agreement with the run: every array has the dtype, shape and
range the run's config implies, for its strategy (``state.GAState.check_told``), and the
numbers agree with each other and with the log: the arrays give the checkpoint's last
log row again (best, mean and worst fitness, the best's metrics, falls, diversity),
whose rows ``rundir.RunLog.check_against`` holds against ``metrics.jsonl``; CMA-ES's
history has each logged generation's fitness and replays to its population, and
NSGA-II's objectives, ranks and crowding are those its metrics give
(``check_told`` of each strategy). The header's JSON holds numbers only, and its stage
bests are gait documents.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from evogait.evolve import make_strategy
from evogait.evolve.checkpoint import CheckpointError, latest_intact
from evogait.evolve.generation import keeps_start, log_row
from evogait.evolve.problem import make_run_problem, start_gait
from evogait.evolve.rundir import TIMING_KEYS, RunDirError, read_config
from evogait.evolve.state import Expected
from evogait.gait import Gait, GaitFileError, gait_from_dict

if TYPE_CHECKING:
    from evogait.evolve.config import RunConfig

_NOT_LOGGED = frozenset({"num_evals", "evaluations"})
"""Row fields of the generation's evaluations, which a told state no longer holds."""


def check_checkpoint(state: dict, cfg: RunConfig, template: Gait, source: str) -> None:
    """Refuse a checkpoint's state (``checkpoint.load_checkpoint``) that is not one this
    run reached: its progress, history and stage bests, its start gait's score, then
    ``check_arrays``. Raises CheckpointError: ``<source>: does not belong to this run (...)``.
    """
    s, g = state["stage"], state["generation"]
    gens = [st.generations for st in cfg.stages]
    shape = (cfg.search.population_size, *make_run_problem(cfg, template).genome_shape)
    problem = None
    if s >= len(gens) or g >= gens[s]:
        problem = f"stage {s + 1} generation {g} is beyond the config's stages"
    elif state["population"].shape != shape:
        problem = f"population shape {state['population'].shape} != {shape}"
    else:
        expected = [(k + 1, j) for k in range(s) for j in range(gens[k])]
        expected += [(s + 1, j) for j in range(g + 1)]
        logged = [(r.get("stage"), r.get("generation")) for r in state["history"]]
        num_bests = s + (g == gens[s] - 1)
        if logged != expected:
            problem = "its history does not match its stage and generation"
        elif len(state["stage_bests"]) != num_bests:
            problem = f"{len(state['stage_bests'])} stage bests, expected {num_bests}"
    if problem:
        raise CheckpointError(f"{source}: does not belong to this run ({problem})")
    _check_start(state, cfg, source)
    check_arrays(state, cfg, template, source)  # every array, per strategy


def _check_start(state: dict, cfg: RunConfig, source: str) -> None:
    """A checkpoint of a keep_start stage holds its start's score, and no other."""
    start = state.get("start")
    expects = keeps_start(cfg) and (state["stage"] > 0 or cfg.search.init.source == "gait")
    ok = (
        isinstance(start, dict)
        and start.get("stage") == state["stage"] + 1
        and (start.get("fitness") is None or isinstance(start.get("fitness"), float))
        and isinstance(start.get("metrics"), dict)
    )
    if expects and not ok:
        raise CheckpointError(
            f"{source}: does not belong to this run (no score of its stage's start gait, "
            "which search.keep_start evaluates)"
        )
    if not expects and start is not None:
        raise CheckpointError(
            f"{source}: does not belong to this run (a start gait's score, but "
            "search.keep_start is off)"
        )


def check_arrays(state: dict, cfg: Any, template: Any, source: str) -> None:
    """Refuse a checkpoint whose arrays this run's config cannot have produced.

    Args:
      state: a checkpoint's state dict whose stage, generation, population shape and
        history the runner has checked.
      cfg: the run's config.
      template: its start gait.
      source: the checkpoint, as the message names it.

    Raises CheckpointError (one line) naming the first thing that does not agree.
    """
    try:
        why = _why_not(state, cfg, template)
    except (KeyError, TypeError, AttributeError, IndexError) as exc:
        why = f"its members' metrics are not an evaluation's ({type(exc).__name__})"
    if why:
        raise CheckpointError(f"{source}: does not belong to this run ({why})")


def _why_not(state: dict, cfg: Any, template: Any) -> str | None:
    s, g = state["stage"], state["generation"]
    strategy = make_strategy(cfg.search.strategy, cfg.search)
    expect = Expected(
        population_size=cfg.search.population_size,
        genome_shape=tuple(make_run_problem(cfg, template).genome_shape),
        lo=strategy.lo,
        hi=strategy.hi,
        generations_told=g + 1,
        num_objectives=len(getattr(strategy, "names", ())),
    )
    try:
        json.dumps([state["history"], state["metrics"], state.get("start")], allow_nan=False)
    except ValueError:
        return "its header holds NaN or inf"
    for k, doc in enumerate(state["stage_bests"], start=1):
        try:
            gait_from_dict(doc, f"stage {k} best")
        except GaitFileError:
            return f"its stage {k} best is not a gait document"
    try:
        told = strategy.state_class.check_told(state, expect)
        if hasattr(strategy, "check_told"):
            rows = [r for r in state["history"] if r.get("stage") == s + 1]
            strategy.check_told(told, rows)
    except ValueError as exc:
        return str(exc)
    row = log_row(cfg, s, g, told, strategy.diversity(told), [], 1.0, start=state.get("start"))
    logged = state["history"][-1]
    for key, value in row.items():
        if key in logged and key not in TIMING_KEYS | _NOT_LOGGED and logged[key] != value:
            return f"its arrays do not give its last log row's {key}"
    return None


def newest_checked(run_dir, strategy: str, what: str, error: type[Exception],
                   allow_pickle: bool = False, warn_fn=None):  # fmt: skip
    """The newest checkpoint of a ``strategy`` run that the run reached, for readers of a
    run directory (``evogait front``, ``evogait repertoire``).

    Args:
      run_dir: the run directory.
      strategy: the strategy whose runs have ``what`` (e.g. 'nsga2').
      what: what the reader shows, for the message (e.g. 'Pareto front').
      error: the reader's one-line error class, raised for a missing directory, a run of
        another strategy, no checkpoint yet, or a damaged checkpoint or one the run did
        not reach.
      allow_pickle: also read a legacy pickle checkpoint (trusted files only).
      warn_fn: told (one line each, as ``evogait resume`` prints them) of each damaged
        newer checkpoint passed over for an older one, and of a legacy one read; None:
        ``warnings.warn``. A reader never falls back silently.

    Returns:
      (config, start gait, checkpoint path, state dict, the strategy's state).
    """

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise error(f"{run_dir}: no such run directory")
    try:
        cfg, sha = read_config(run_dir)
        if cfg.search.strategy != strategy:
            raise error(
                f"{run_dir}: strategy {cfg.search.strategy!r} has no {what} "
                f"(only strategy '{strategy}' runs have one)"
            )
        found = latest_intact(run_dir, sha, allow_pickle=allow_pickle, warn_fn=warn_fn or _warn)
        template = start_gait(cfg)
        if found is not None:  # one the run reached, every array checked
            check_checkpoint(found[1], cfg, template, str(found[0]))
    except (RunDirError, CheckpointError, GaitFileError) as exc:
        raise error(str(exc)) from None
    if found is None:
        raise error(f"{run_dir}: no checkpoint yet (no generation has finished)")
    path, data = found
    try:
        state = make_strategy(strategy, cfg.search).state_class.from_dict(data)
    except (KeyError, ValueError) as exc:
        raise error(f"{path}: {exc}") from None
    return cfg, template, path, data, state


def _warn(line: str) -> None:
    warnings.warn(line, stacklevel=4)


__all__ = ["check_arrays", "check_checkpoint", "newest_checked"]
