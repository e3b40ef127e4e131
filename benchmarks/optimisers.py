"""Optimiser benchmark: the thesis GA vs CMA-ES (vs NSGA-II) at equal evaluation budgets.

Every registered optimiser (``evogait.evolve.STRATEGIES`` but the repertoire) runs every task of
``experiments/optimisers/<task>.toml`` with the same population and generations, over
``--seeds`` seeds (0..N-1). Per task it prints one row per strategy: evaluations per
run (from the logs' ``num_evals``), the best fitness so far at the task's common budget
B (median and IQR over seeds) and at the run's own end, the evaluations each run took
to reach a target (median over seeds; default target: the thesis GA's median final best,
so "evaluations for CMA-ES / NSGA-II to match the GA"; runs that never reach it count as
not reached), the median wall time per run and evaluations/s. It plots best-so-far
against evaluations (median line, IQR band, one panel per task; ``--plot``) and writes
``<out>/summary.json``.

Equal budgets: generation 0 is the evaluated initial population and CMA-ES evaluates
all P members every generation, but the GA does not re-evaluate its elites, so it uses
P + (G - 1)(P - E) evaluations, not P x G. Evaluations are therefore counted from the
log (and checked against that plan), curves are drawn against them, and "best@B"
compares every strategy at B, the fewest evaluations any of a task's strategies used
(the GA's): each run's best-so-far over its generations that end within B. CMA-ES
logs the best of its current generation, so "best" is always the running maximum of
the logged ``best_fitness``.

Tasks and per-strategy settings: ``STRATEGY_OVERRIDES`` below (e.g. CMA-ES' sigma0,
large for a random start). A strategy not registered yet, or a task whose config the
current evogait refuses (the oscillator genome, ``[search.period]``, a random start for
CMA-ES before they are merged), is skipped with a printed note. Runs live in
``<out>/<task>/<strategy>/seed<k>``: finished runs are read, not run again, and
unfinished ones resume, so an interrupted benchmark continues where it stopped when the
same command is run again. ``<out>/summary.json`` and the default plot
``<out>/optimisers.png`` are the benchmark's own and are written again each time; a
``--plot`` file elsewhere follows the one output rule (``evogait.outputs``): an existing
one is replaced only with ``--force``, and neither it nor ``<out>`` may lie in the tree of
a run directory.

Runtime. Before starting it plays one rollout per task (one core) and prints the
expected wall time. A 5-cycle thesis rollout (59 s simulated) takes ~0.6 s of one core
here when the gait walks, a 30 s rollout ~0.33 s (fallen gaits stop early, so these are
upper bounds). The defaults (5 seeds, population 16 x 10 generations, 2 workers) take
~15 min on this 2-core machine with today's 2 strategies x 2 thesis tasks, ~36 min once
all 3 strategies x 4 tasks run.

Full version (``experiments/optimisers/*.toml``): population 100 x 100 generations,
4 tasks x 3 strategies x 5 seeds = 60 runs, 580,200 evaluations (9,010 per GA run,
10,000 per CMA-ES or NSGA-II run), about 2 x 145,050 x 0.6 s + 2 x 145,050 x 0.33 s
= 270,000 core-s = 75 core-hours. In one hour that needs at least 75 cores; since a
generation waits for its slowest rollout and runs go one after another, use ~136 cores
(a Ray cluster) as four processes, one per task, each ``--workers 34 --backend ray
--address auto`` (3 rounds of 100 rollouts per generation: 15 runs x 100 x 3 x 0.6 s
= 45 min for a thesis task).

Run: python benchmarks/optimisers.py [--tasks thesis_058,thesis_17,...]
         [--strategies thesis_ga,cmaes,nsga2] [--seeds 5] [--population 16]
         [--generations 10] [--workers 2] [--backend threads] [--out runs/optimisers]
         [--target TASK=VALUE ...] [--plot FILE.png [--force]] [--cycles N] [--duration S]
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from evogait.atomic import atomic_write_json
from evogait.errors import EvogaitError, InputError
from evogait.evolve import STRATEGIES
from evogait.evolve.config import ConfigError, RunConfig, parse_config
from evogait.evolve.rundir import LOG, load_run_config, read_rows
from evogait.outputs import OutputError, check_output
from evogait.outputs import run_dir_of as run_tree_of

OPTIMISERS = tuple(name for name in STRATEGIES if name != "repertoire")
"""The strategies this benchmark compares: the repertoire fills a grid of behaviours
(quality diversity, its own objective), so it is no optimiser of a task's one fitness."""

TASKS_DIR = Path(__file__).resolve().parents[1] / "experiments" / "optimisers"
TASKS = ("thesis_058", "thesis_17", "fast_scratch", "fast_original")
"""The study's tasks, in table order: ``TASKS_DIR/<task>.toml`` (full size)."""
STRATEGY_ORDER = ("thesis_ga", "cmaes", "nsga2")
"""Table and plot order; registered strategies not listed here come after."""
STRATEGY_OVERRIDES: dict[str, dict[str, dict]] = {
    # Per strategy, per task ("*": every task): config overrides on the task's file.
    "thesis_ga": {"*": {"search": {"strategy": "thesis_ga"}}},
    "cmaes": {
        "*": {"search": {"strategy": "cmaes"}},
        # 0.003 of the tick range (~3 ticks a gene) is tuned for the matrix around the
        # original gait; larger and every sampled gait falls.
        "thesis_058": {"search": {"cmaes": {"sigma0": 0.003}}},
        "thesis_17": {"search": {"cmaes": {"sigma0": 0.003}}},
        "fast_original": {"search": {"cmaes": {"sigma0": 0.003}}},
        # A random start is far from any gait: search wide.
        "fast_scratch": {"search": {"cmaes": {"sigma0": 0.2}}},
    },
    # NSGA-II trades the task's own fitness off against heading change and energy, so
    # its best-by-fitness compares with the single-objective strategies; falls are a
    # constraint (its default). The thesis' operators vary the genome, as for the GA.
    "nsga2": {
        "*": {
            "search": {
                "strategy": "nsga2",
                "nsga2": {"objectives": ["fitness", "heading", "energy"]},
            }
        },
    },
}
DEFAULT_POPULATION = 16
DEFAULT_GENERATIONS = 10
"""Sized for the shared 2-core machine: the whole benchmark in under ~45 min."""
FALLBACK_S_PER_SIM_S = 0.012
"""Core-seconds per simulated second if the timing rollout fails (0.6 s per 59 s)."""


def deep_merge(base: dict, extra: dict) -> dict:
    """``base`` with ``extra``'s keys, tables merged recursively (a new dict)."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def ga_sizes(population: int) -> dict:
    """The thesis' elites and tournament (10 of 100) scaled to ``population``."""
    elites = max(1, round(population / 10))
    return {"num_elites": elites, "tournament_size": min(population, max(3, elites))}


def task_data(task: str) -> dict:
    """The task's config file as plain data (InputError if it is missing or malformed)."""
    path = TASKS_DIR / f"{task}.toml"
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: {exc}") from None


def run_config(task: str, strategy: str, seed: int, args) -> RunConfig:
    """The config of one run; ConfigError (one line) if this evogait refuses it."""
    data = task_data(task)
    overrides = STRATEGY_OVERRIDES.get(strategy, {"*": {"search": {"strategy": strategy}}})
    for key in ("*", task):
        data = deep_merge(data, overrides.get(key, {}))
    data = deep_merge(
        data,
        {
            "name": f"{task}-{strategy}-s{seed}",
            "seed": seed,
            "search": {"population_size": args.population, **ga_sizes(args.population)},
            "evaluation": {"backend": args.backend, "workers": args.workers},
        },
    )
    data["stages"] = [{**st, "generations": args.generations} for st in data["stages"]]
    if args.address:
        data["evaluation"]["address"] = args.address
    sim = data.setdefault("simulation", {})
    if args.cycles is not None and sim.get("duration_s") is None:
        sim["num_cycles"] = args.cycles  # trial runs only: not the study's length
    if args.duration is not None and sim.get("duration_s") is not None:
        sim["duration_s"] = args.duration
    return parse_config(data, f"{task}.toml ({strategy})")


def planned_evals(cfg: RunConfig) -> list[int] | None:
    """Evaluations per generation the strategy should log; None: not known here.

    The GA (tournament selection) evaluates generation 0 and then only its P - E
    children; CMA-ES evaluates every member every generation.
    """
    s = cfg.search
    gens = sum(st.generations for st in cfg.stages)
    if s.strategy == "thesis_ga" and s.selection == "tournament":
        return [s.population_size] + [s.population_size - s.num_elites] * (gens - 1)
    if s.strategy in ("cmaes", "thesis_ga"):
        return [s.population_size] * gens
    return None


def seconds_per_eval(cfg: RunConfig) -> float:
    """Core-seconds of one rollout of the task's start genome (compile included)."""
    from evogait.evaluate import make_evaluator
    from evogait.evolve.problem import make_run_problem, run_eval_spec, start_gait

    template = start_gait(cfg)
    try:
        problem = make_run_problem(cfg, template)
        genome = problem.encode(problem.template)[None]
        with make_evaluator("threads", 1) as evaluate:
            t0 = time.perf_counter()
            evaluate(run_eval_spec(cfg, problem), genome, cfg.stages[0].mass_kg)
            return time.perf_counter() - t0
    except Exception:  # an estimate only: never stop the benchmark for it
        sim = cfg.simulation
        sim_s = sim.duration_s or sim.num_cycles * template.period_s
        return sim_s * FALLBACK_S_PER_SIM_S


def run_dir_of(out: Path, task: str, strategy: str, seed: int) -> Path:
    return out / task / strategy / f"seed{seed}"


def log_rows(run_dir: Path) -> list[dict]:
    """The run's log rows in generation order (none if it has no log yet)."""
    path = run_dir / LOG
    return read_rows(path.read_bytes())[0] if path.is_file() else []


def check_same_config(run_dir: Path, cfg: RunConfig) -> None:
    """An existing run directory holds this run (execution settings aside)."""
    held = load_run_config(run_dir).model_dump(mode="json", exclude={"evaluation"})
    if held != cfg.model_dump(mode="json", exclude={"evaluation"}):
        raise InputError(
            f"{run_dir} holds a run of another config (changed --population, "
            "--generations, --cycles or a task file?); use another --out or remove it"
        )


def execute(run_dir: Path, cfg: RunConfig, args, label: str) -> None:
    """Create the run (if new) and run or resume it to its end; finished runs are left."""
    from evogait.evolve.runner import create_run, run_evolution

    if (run_dir / "config.json").is_file():
        check_same_config(run_dir, cfg)
        if (run_dir / "best.json").is_file():
            print(f"{label}: finished earlier, read from {run_dir}", file=sys.stderr)
            return
    else:
        create_run(cfg, run_dir)
    done = len(log_rows(run_dir))
    total = sum(st.generations for st in cfg.stages)
    if done:
        print(f"{label}: resuming after generation {done}/{total}", file=sys.stderr)
    execution = {"backend": args.backend, "workers": args.workers}
    if args.address:
        execution["address"] = args.address

    def progress(row: dict) -> None:
        best = "n/a" if row["best_fitness"] is None else f"{row['best_fitness']:+.4f}"
        print(
            f"  {label}: generation {row['done']}/{row['total']}, best {best}, "
            f"{row['num_evals']} evaluations, ETA {row['eta_s']:.0f} s",
            file=sys.stderr,
            flush=True,
        )

    run_evolution(
        run_dir,
        progress_fn=progress,
        execution=execution,
        warn_fn=lambda line: print(line, file=sys.stderr),
    )


def run_result(run_dir: Path, cfg: RunConfig) -> dict:
    """One finished run as the table needs it: its curve, evaluations and time.

    Raises ValueError when the log is incomplete or its evaluations differ from the
    plan of a strategy whose plan is known.
    """
    rows = log_rows(run_dir)
    total = sum(st.generations for st in cfg.stages)
    if len(rows) != total:
        raise ValueError(f"{run_dir}: {len(rows)} of {total} generations logged")
    # 'evaluations' (rollouts) exists only in robust runs; the tasks are nominal.
    per_gen = [int(r.get("evaluations", r["num_evals"])) for r in rows]
    plan = planned_evals(cfg)
    note = None
    if plan is not None and per_gen != plan:
        raise ValueError(f"{run_dir}: evaluations per generation {per_gen} != planned {plan}")
    if plan is None:
        note = f"{cfg.search.strategy}: evaluations counted from the log ({per_gen[:3]}...)"
    best = [-math.inf if r["best_fitness"] is None else r["best_fitness"] for r in rows]
    wall_s = float(sum(r["wall_s"] for r in rows))
    return {
        "seed": cfg.seed,
        "run_dir": str(run_dir),
        "evals": np.cumsum(per_gen).tolist(),
        "best": np.maximum.accumulate(best).tolist(),  # best so far
        "num_evals": int(sum(per_gen)),
        "wall_s": wall_s,
        "evals_per_s": sum(per_gen) / wall_s if wall_s > 0 else None,
        "note": note,
    }


def best_at(run: dict, budget: float) -> float:
    """Best-so-far over the run's generations that end within ``budget`` evaluations."""
    k = int(np.searchsorted(run["evals"], budget, side="right"))
    return run["best"][k - 1] if k else -math.inf


def evals_to(run: dict, target: float) -> int | None:
    """Evaluations when the run's best first reached ``target``; None: never."""
    hit = [e for e, b in zip(run["evals"], run["best"], strict=True) if b >= target]
    return hit[0] if hit else None


def quartiles(values: list[float]) -> tuple[float, float, float]:
    q = np.percentile(np.asarray(values, dtype=float), [25, 50, 75])
    return float(q[0]), float(q[1]), float(q[2])


def finite(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def summarise(task: str, runs: dict[str, list[dict]], target: float | None) -> dict:
    """Per-strategy statistics of a task's finished runs (JSON-ready)."""
    budget = min(r["num_evals"] for rs in runs.values() for r in rs)
    if target is None and runs.get("thesis_ga"):
        target = quartiles([r["best"][-1] for r in runs["thesis_ga"]])[1]
        target_from = "thesis_ga median final best"
    else:
        target_from = "--target" if target is not None else None
    out = {"common_budget": budget, "target": finite(target) if target is not None else None}
    out["target_from"], out["strategies"] = target_from, {}
    for strategy, rs in runs.items():
        at_b = [best_at(r, budget) for r in rs]
        final = [r["best"][-1] for r in rs]
        hits = [evals_to(r, target) if target is not None else None for r in rs]
        # Median over seeds with "not reached" as infinitely many evaluations.
        to_target = None
        if target is not None:
            med = float(np.median([math.inf if h is None else h for h in hits]))
            to_target = finite(med)
        rates = [r["evals_per_s"] for r in rs if r["evals_per_s"]]
        out["strategies"][strategy] = {
            "seeds": [r["seed"] for r in rs],
            "run_dirs": [r["run_dir"] for r in rs],
            "num_evals": sorted({r["num_evals"] for r in rs}),
            "best_at_budget": [finite(v) for v in at_b],
            "best_at_budget_q": [finite(v) for v in quartiles(at_b)],
            "best_final": [finite(v) for v in final],
            "best_final_q": [finite(v) for v in quartiles(final)],
            "evals_to_target": hits,
            "evals_to_target_median": to_target,
            "num_reached": sum(h is not None for h in hits) if target is not None else None,
            "wall_s_median": float(np.median([r["wall_s"] for r in rs])),
            "evals_per_s_median": float(np.median(rates)) if rates else None,
            "curves": [{"evals": r["evals"], "best": [finite(b) for b in r["best"]]} for r in rs],
        }
    return out


def _f(x: float | None, fmt: str = "+.4f") -> str:
    return "n/a" if x is None else format(x, fmt)


def _q(q: list) -> str:
    return f"{_f(q[1])} [{_f(q[0])}, {_f(q[2])}]"


def table(summary: dict) -> str:
    """One task's rows as a fixed-width text table."""
    head = (
        f"{'strategy':<10} {'evals/run':>9}  {'best@B median [IQR]':<27}  "
        f"{'best@end median [IQR]':<27}  {'evals to target':>15} {'reached':>7}  "
        f"{'wall/run':>8} {'evals/s':>7}"
    )
    lines = [head]
    for name, s in summary["strategies"].items():
        evals = "/".join(str(n) for n in s["num_evals"])
        n = len(s["seeds"])
        if summary["target"] is None:
            to, reached = "n/a", "n/a"
        else:
            med = s["evals_to_target_median"]
            to = "not reached" if med is None else f"{med:.0f}"
            reached = f"{s['num_reached']}/{n}"
        lines.append(
            f"{name:<10} {evals:>9}  {_q(s['best_at_budget_q']):<27}  "
            f"{_q(s['best_final_q']):<27}  {to:>15} {reached:>7}  "
            f"{s['wall_s_median']:>7.1f}s {_f(s['evals_per_s_median'], '.2f'):>7}"
        )
    return "\n".join(lines)


def task_line(task: str, cfg: RunConfig, summary: dict, num_seeds: int) -> str:
    sim = cfg.simulation
    length = f"{sim.duration_s:g} s" if sim.duration_s else f"{sim.num_cycles} cycles"
    masses = " -> ".join(f"{st.mass_kg:g}" for st in cfg.stages)
    target = summary["target"]
    tgt = "none" if target is None else f"{target:+.4f} ({summary['target_from']})"
    return (
        f"{task}: {masses} kg, {length}, fitness {cfg.fitness.distance}, "
        f"{cfg.search.representation}; {num_seeds} seeds, population "
        f"{cfg.search.population_size} x {sum(st.generations for st in cfg.stages)} "
        f"generations; B = {summary['common_budget']} evaluations; target {tgt}"
    )


def plot(summaries: dict[str, dict], path: Path) -> None:
    """Best-so-far against evaluations: median line and IQR band, one panel per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from evogait.viz.plots import write_figure

    n = len(summaries)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols, 4.2 * rows), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    names = sorted({s for sm in summaries.values() for s in sm["strategies"]}, key=_order)
    for ax, (task, sm) in zip(axes.flat, summaries.items(), strict=False):
        for name, s in sm["strategies"].items():
            colour = colours[names.index(name) % len(colours)]
            # Step-interpolate every seed's curve onto the union of evaluation counts.
            xs = np.unique(np.concatenate([c["evals"] for c in s["curves"]]))
            ys = []
            for c in s["curves"]:
                best = np.array([-np.inf if b is None else b for b in c["best"]])
                k = np.searchsorted(c["evals"], xs, side="right") - 1
                ys.append(np.where(k >= 0, best[np.maximum(k, 0)], np.nan))
            lo, med, hi = np.nanpercentile(np.where(np.isfinite(ys), ys, np.nan), [25, 50, 75], 0)
            ax.step(xs, med, where="post", color=colour, label=f"{name} (n={len(ys)})")
            ax.fill_between(xs, lo, hi, step="post", color=colour, alpha=0.2, lw=0)
            ax.plot(xs[-1], med[-1], "o", color=colour, ms=4)  # the final best
        if sm["target"] is not None:
            ax.axhline(sm["target"], color="grey", ls="--", lw=0.8, label="target")
        ax.axvline(sm["common_budget"], color="grey", ls=":", lw=0.8, label="B")
        ax.set_title(task)
        ax.set_xlabel("evaluations")
        ax.set_ylabel("best fitness so far")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle("Optimiser benchmark: median and IQR over seeds", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_figure(fig, path)  # the house style's 110 dpi, written whole
    plt.close(fig)


def _order(name: str) -> tuple[int, str]:
    return (STRATEGY_ORDER.index(name) if name in STRATEGY_ORDER else len(STRATEGY_ORDER), name)


def parse_targets(items: list[str], tasks: list[str]) -> dict[str, float]:
    targets = {}
    for item in items:
        task, sep, value = item.partition("=")
        if not sep or task not in tasks:
            raise InputError(f"--target: expected TASK=VALUE with TASK in {tasks}, got {item!r}")
        try:
            targets[task] = float(value)
        except ValueError:
            raise InputError(f"--target: not a number: {value!r}") from None
    return targets


def _names(text: str | None, default: list[str]) -> list[str]:
    """A comma list of names, or ``default`` when the flag was not given."""
    if text is None:
        return default
    return [x.strip() for x in text.split(",") if x.strip()]


def estimate_s(cfg: RunConfig, done: int, s_per_eval: float, workers: int) -> float:
    """Wall seconds for the generations left: each waits for its slowest worker."""
    plan = planned_evals(cfg) or [cfg.search.population_size] * sum(
        st.generations for st in cfg.stages
    )
    return sum(math.ceil(n / workers) * s_per_eval for n in plan[done:])


def build_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default=None, help=f"comma list (default: {','.join(TASKS)})")
    ap.add_argument(
        "--strategies", default=None, help="comma list (default: every registered strategy)"
    )
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per task and strategy")
    ap.add_argument("--population", type=int, default=DEFAULT_POPULATION)
    ap.add_argument("--generations", type=int, default=DEFAULT_GENERATIONS)
    ap.add_argument("--workers", type=int, default=2, help="evaluation workers per run")
    ap.add_argument("--backend", default="threads", help="threads, processes or ray")
    ap.add_argument("--address", default=None, help="Ray cluster address (--backend ray)")
    ap.add_argument("--out", default="runs/optimisers", help="folder of the runs and summary")
    ap.add_argument(
        "--target", action="append", default=[], metavar="TASK=VALUE",
        help="target fitness of a task (default: the thesis GA's median final best)",
    )  # fmt: skip
    ap.add_argument("--plot", default=None, help="PNG file (default: <out>/optimisers.png)")
    ap.add_argument("--force", action="store_true", help="replace an existing --plot file")
    ap.add_argument("--cycles", type=int, default=None, help="trial runs: cycles per rollout")
    ap.add_argument("--duration", type=float, default=None, help="trial runs: s per rollout")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.population < 2 or args.generations < 1 or args.workers < 1:
        ap.error("--seeds, --generations and --workers must be at least 1, --population 2")
    return args


def main(argv: list[str] | None = None) -> int:
    args = build_args(argv)
    if hasattr(sys.stdout, "reconfigure"):  # notes and tables between progress lines
        sys.stdout.reconfigure(line_buffering=True)
    out = Path(args.out)
    try:
        tasks = _names(args.tasks, list(TASKS))
        for task in tasks:
            if task not in TASKS:
                raise InputError(f"--tasks: unknown task {task!r}; tasks: {', '.join(TASKS)}")
        strategies = sorted(_names(args.strategies, list(OPTIMISERS)), key=_order)
        for strategy in strategies:
            if strategy in STRATEGIES and strategy not in OPTIMISERS:
                raise InputError(
                    f"--strategies: {strategy!r} is not an optimiser of one fitness "
                    f"(compared here: {', '.join(OPTIMISERS)})"
                )
        targets = parse_targets(args.target, tasks)
        check_outputs(args, out)  # before any rollout
        return _benchmark(args, out, tasks, strategies, targets)
    except EvogaitError as exc:
        print(f"optimisers.py: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted; run the same command again to continue", file=sys.stderr)
        return 130


def check_outputs(args: argparse.Namespace, out: Path) -> None:
    """The one output rule for what the benchmark writes, before it runs anything.

    ``<out>`` (the runs' folder) and its own summary.json and default plot may not lie in
    a run directory's tree; an explicit ``--plot`` file is refused if it exists without
    ``--force``, and never lies in a run's tree (its own runs' included).

    Args:
      args: the parsed command line.
      out: the ``--out`` folder.
    """
    run = run_tree_of(out / "summary.json")
    if run is not None:
        raise OutputError(f"--out {out} lies among the files of run directory {run}")
    for path in (out / "summary.json", out / "optimisers.png"):
        if path.parent.is_dir():
            check_output(path, force=True)
    if args.plot is not None:
        check_output(args.plot, force=args.force)


def _benchmark(args, out: Path, tasks, strategies, targets) -> int:
    seeds = range(args.seeds)
    skipped: list[dict] = []
    plan: dict[tuple[str, str], RunConfig] = {}  # seed-0 configs of what will run
    for strategy in strategies:
        if strategy not in STRATEGIES and strategy not in STRATEGY_OVERRIDES:
            raise InputError(
                f"--strategies: unknown strategy {strategy!r}; registered: {', '.join(STRATEGIES)}"
            )
        if strategy not in STRATEGIES:  # planned (nsga2) but not merged yet
            note = f"strategy {strategy!r} is not registered (yet) in evogait.evolve.STRATEGIES"
            skipped.append({"task": "*", "strategy": strategy, "reason": note})
            print(f"note: skipping {note}")
            continue
        for task in tasks:
            try:
                plan[task, strategy] = run_config(task, strategy, 0, args)
            except ConfigError as exc:
                skipped.append({"task": task, "strategy": strategy, "reason": str(exc)})
                print(f"note: skipping {exc}")
    if not plan:
        raise InputError("nothing to run: every task / strategy was skipped")
    # Expected runtime from one timing rollout per task.
    s_per_eval: dict[str, float] = {}
    total_s = total_evals = 0.0
    for (task, strategy), cfg in plan.items():
        if task not in s_per_eval:
            s_per_eval[task] = seconds_per_eval(cfg)
        for seed in seeds:
            run_dir = run_dir_of(out, task, strategy, seed)
            done = len(log_rows(run_dir))  # generations already run (resume)
            evals = planned_evals(cfg) or [cfg.search.population_size] * args.generations
            total_evals += sum(evals[done:])
            total_s += estimate_s(cfg, done, s_per_eval[task], args.workers)
    rollouts = ", ".join(f"{t} {s:.2f} s" for t, s in s_per_eval.items())
    print(
        f"{len(plan) * args.seeds} runs ({len(plan)} task/strategy pairs x {args.seeds} seeds), "
        f"{total_evals:.0f} evaluations left; one rollout on one core: {rollouts}; "
        f"expected runtime ~{total_s / 60:.1f} min on {args.workers} workers "
        "(an upper bound: fallen gaits stop early)",
        flush=True,
    )
    # Run: seed-major, so an interrupted benchmark has every pair at similar seeds.
    t0 = time.monotonic()
    results: dict[str, dict[str, list[dict]]] = {t: {} for t in tasks}
    num, count = len(plan) * args.seeds, 0
    notes = set()
    for seed in seeds:
        for task, strategy in sorted(plan, key=lambda p: (tasks.index(p[0]), _order(p[1]))):
            count += 1
            cfg = run_config(task, strategy, seed, args)
            run_dir = run_dir_of(out, task, strategy, seed)
            label = f"[{count}/{num}] {task} {strategy} seed {seed}"
            execute(run_dir, cfg, args, label)
            try:
                r = run_result(run_dir, cfg)
            except ValueError as exc:
                raise InputError(str(exc)) from None
            if r["note"]:
                notes.add(r["note"])
            results[task].setdefault(strategy, []).append(r)
            print(
                f"{label}: best {r['best'][-1]:+.4f} after {r['num_evals']} evaluations, "
                f"{r['wall_s']:.1f} s",
                file=sys.stderr,
                flush=True,
            )
    for note in sorted(notes):
        print(f"note: {note}")
    summaries = {}
    for task in tasks:
        if not results[task]:
            continue
        sm = summarise(task, results[task], targets.get(task))
        summaries[task] = sm
        cfg = next(c for (t, _), c in plan.items() if t == task)
        print()
        print(task_line(task, cfg, sm, args.seeds))
        print(table(sm))
    plot_path = Path(args.plot) if args.plot else out / "optimisers.png"
    plot(summaries, plot_path)
    summary = {
        "tasks": summaries,
        "skipped": skipped,
        "settings": {
            "seeds": args.seeds,
            "population_size": args.population,
            "generations": args.generations,
            "cycles": args.cycles,
            "duration_s": args.duration,
            "strategies": [s for s in strategies if s in STRATEGIES],
            "overrides": STRATEGY_OVERRIDES,
        },
        "wall_s": time.monotonic() - t0,
    }
    atomic_write_json(out / "summary.json", summary)
    print(
        "\nbest@B: best so far within B evaluations (the fewest any of the task's strategies "
        "used); evaluations are counted from the logs: the GA does not re-evaluate its "
        "elites (P + (G-1)(P-E)), CMA-ES evaluates P every generation"
    )
    print(f"plot: {plot_path}; summary: {out / 'summary.json'}; {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
