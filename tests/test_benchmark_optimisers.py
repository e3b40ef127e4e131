"""benchmarks/optimisers.py with a tiny budget: budgets, table, reruns, resume, configs."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
from pathlib import Path

import pytest

from evogait.evolve import STRATEGIES
from evogait.evolve.config import ConfigError, load_config
from evogait.evolve.rundir import TIMING_KEYS

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("optimisers", ROOT / "benchmarks/optimisers.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

P, G = 4, 2  # population 4 (1 elite), 2 generations, 1 cycle of the original gait
TINY = ["--tasks", "thesis_058", "--seeds", "2", "--population", str(P)]
TINY += ["--generations", str(G), "--cycles", "1", "--workers", "1"]
STRATS = ["thesis_ga", "cmaes", "nsga2"]  # nsga2: a note until it is registered
RAN = [s for s in STRATS if s in STRATEGIES]
BUDGET = {"thesis_ga": P + (G - 1) * (P - 1)}  # the GA does not re-evaluate its elite
"""Evaluations per run; every other strategy evaluates all P members each generation."""


def run(capsys, out: Path, *extra: str) -> tuple[int, str]:
    rc = bench.main([*TINY, "--strategies", ",".join(STRATS), "--out", str(out), *extra])
    captured = capsys.readouterr()
    return rc, captured.out + captured.err


def rows(run_dir: Path) -> list[dict]:
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(x).items() if k not in TIMING_KEYS} for x in lines]


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """One tiny benchmark (2 seeds x the registered strategies), run once for the module."""
    out = tmp_path_factory.mktemp("bench") / "a"
    buf = io.StringIO()  # capsys is per test; the table is on stdout
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        rc = bench.main([*TINY, "--strategies", ",".join(STRATS), "--out", str(out)])
    assert rc == 0, buf.getvalue()
    return out, buf.getvalue()


def test_budget_table_and_summary(smoke):
    out, text = smoke
    summary = json.loads((out / "summary.json").read_text())
    task = summary["tasks"]["thesis_058"]
    assert list(task["strategies"]) == RAN
    for strategy in RAN:
        budget = BUDGET.get(strategy, P * G)
        for seed in (0, 1):
            logged = rows(out / "thesis_058" / strategy / f"seed{seed}")
            assert len(logged) == G
            assert sum(r["num_evals"] for r in logged) == budget
            # Curves are the running best of the logged best fitness.
            best = max(r["best_fitness"] for r in logged)
            assert task["strategies"][strategy]["best_final"][seed] == pytest.approx(best)
        assert task["strategies"][strategy]["num_evals"] == [budget]
    assert task["common_budget"] == min(BUDGET.get(s, P * G) for s in RAN)
    # The default target is the GA's median final best.
    finals = sorted(task["strategies"]["thesis_ga"]["best_final"])
    assert task["target"] == pytest.approx(sum(finals) / 2)
    # Printed table: a header, then one row per strategy run.
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("strategy "))
    table = lines[head + 1 : head + 1 + len(RAN)]
    assert [line.split()[0] for line in table] == RAN
    assert [int(line.split()[1]) for line in table] == [BUDGET.get(s, P * G) for s in RAN]
    assert lines[head + 1 + len(RAN)].strip() == ""  # and no more rows
    if "nsga2" not in STRATEGIES:
        assert "skipping strategy 'nsga2'" in text
    assert "expected runtime" in text
    assert (out / "optimisers.png").stat().st_size > 10_000


def test_same_seed_same_best(smoke, tmp_path, capsys):
    out, _ = smoke
    rc, _ = run(capsys, tmp_path / "b")
    assert rc == 0
    a = json.loads((out / "summary.json").read_text())["tasks"]["thesis_058"]
    b = json.loads((tmp_path / "b" / "summary.json").read_text())["tasks"]["thesis_058"]
    for strategy in RAN:
        for key in ("best_final", "best_at_budget", "evals_to_target"):
            assert a["strategies"][strategy][key] == b["strategies"][strategy][key]
        for seed in (0, 1):
            rel = Path("thesis_058", strategy, f"seed{seed}")
            assert rows(out / rel) == rows(tmp_path / "b" / rel)


def test_finished_runs_are_read_not_rerun(smoke, capsys):
    out, _ = smoke
    logs = sorted(out.glob("*/*/*/metrics.jsonl"))
    before = [p.read_bytes() for p in logs]
    rc, text = run(capsys, out)
    assert rc == 0
    assert text.count("finished earlier") == 2 * len(RAN)
    assert [p.read_bytes() for p in logs] == before


def test_interrupted_run_resumes_to_the_same_result(smoke, tmp_path, capsys):
    from evogait.evolve.runner import create_run, run_evolution

    out, _ = smoke
    args = bench.build_args([*TINY, "--out", str(tmp_path)])
    run_dir = bench.run_dir_of(tmp_path, "thesis_058", "cmaes", 0)
    create_run(bench.run_config("thesis_058", "cmaes", 0, args), run_dir)

    def stop(row: dict) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_evolution(run_dir, progress_fn=stop)
    assert len(rows(run_dir)) == 1
    rc = bench.main([*TINY, "--strategies", "cmaes", "--seeds", "1", "--out", str(tmp_path)])
    assert rc == 0
    assert "resuming after generation 1/2" in capsys.readouterr().err
    done = out / "thesis_058" / "cmaes" / "seed0"
    assert rows(run_dir) == rows(done)
    assert (run_dir / "best.json").read_bytes() == (done / "best.json").read_bytes()


def test_other_config_in_out_is_refused(smoke, capsys):
    out, _ = smoke
    rc, text = run(capsys, out, "--population", "5")
    assert rc == 2
    assert "holds a run of another config" in text


@pytest.mark.parametrize("task", bench.TASKS)
def test_task_configs(task):
    """Every task file loads, or is refused only for a part not merged yet."""
    unmerged = ("oscillator", "period", "random")
    try:
        cfg = load_config(bench.TASKS_DIR / f"{task}.toml")
    except ConfigError as exc:
        assert not task.startswith("thesis") and any(k in str(exc) for k in unmerged), exc
    else:
        assert cfg.search.population_size == 100 and cfg.stages[0].generations == 100
    args = bench.build_args(TINY)
    for strategy in bench.OPTIMISERS:
        try:
            cfg = bench.run_config(task, strategy, 3, args)
        except ConfigError as exc:
            assert not task.startswith("thesis"), exc
            continue
        assert (cfg.search.strategy, cfg.seed, cfg.search.population_size) == (strategy, 3, P)
        assert [st.generations for st in cfg.stages] == [G]


def test_ga_sizes_keep_the_thesis_ratio():
    assert bench.ga_sizes(100) == {"num_elites": 10, "tournament_size": 10}
    assert bench.ga_sizes(4) == {"num_elites": 1, "tournament_size": 3}
