"""search.keep_start: each stage scores its start gait once, and never ends below it."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from tiny_run import TINY, assert_same_run, final

from evogait.evaluate import make_evaluator
from evogait.evolve.checkpoint import (
    CheckpointError,
    find_latest,
    load_checkpoint,
    save_checkpoint,
)
from evogait.evolve.config import QUICK, parse_config, with_overrides
from evogait.evolve.problem import run_eval_spec, start_gait
from evogait.evolve.rundir import read_config
from evogait.evolve.runner import create_run, run_evolution
from evogait.gait import gait_to_dict, load_gait
from evogait.viz.report import start_line
from evogait.viz.rundata import load_run

CURRICULUM = [{"mass_kg": 0.58, "generations": 2}, {"mass_kg": 1.3, "generations": 3}]
# A 3-column genome cannot hold the original gait: no member comes near it, so the start
# stays the best (the thesis GA, CMA-ES and NSGA-II alike).
LOSSY = {"num_timestamps": 3}


def cfg_with(**kw):
    return parse_config({**TINY, **kw})


def score(cfg, gait, mass_kg, variant_key=None):
    """(fitness, metrics) of ``gait`` evaluated on its own with the run's task."""
    with make_evaluator("threads", 1) as evaluate:
        fit, metrics = evaluate(run_eval_spec(cfg, None, variant_key), [gait], mass_kg)
    return float(fit[0]), metrics[0]


def body(doc: dict) -> dict:
    """A gait document without its name and meta: the gait itself."""
    return {k: v for k, v in doc.items() if k not in ("name", "meta")}


def rows_of(run):
    return [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]


def stop_at(stage: int, generation: int):
    def progress(row: dict) -> None:
        if (row["stage"], row["generation"]) == (stage, generation):
            raise KeyboardInterrupt

    return progress


def test_a_6x20_run_of_the_quick_default_from_the_original_never_ends_below_it(tmp_path):
    """The issue's case: 6 x 20, seed 7 of the quick default (whose 5-cycle run ended at
    +0.553 below the original's +0.586), here on 2 cycles, where the GA's best, +0.235,
    was also below the original's +0.241 (measured before keep_start)."""
    cfg = with_overrides(
        QUICK, {"generations": 6, "population_size": 20, "seed": 7, "num_cycles": 2}
    )
    assert cfg.search.keep_start and cfg.search.init.gait == "original"
    run = create_run(cfg, tmp_path / "run")
    result = run_evolution(run)
    start, start_metrics = score(cfg, start_gait(cfg), 0.58)
    rows = rows_of(run)
    assert result["best_fitness"] >= start
    assert all(r["best_fitness"] >= start for r in rows)
    assert rows[0]["start_fitness"] == start  # one evaluation of the gait itself
    assert rows[0]["num_evals"] == 21 and [r["num_evals"] for r in rows[1:]] == [17] * 5
    best = load_gait(run / "best.json")
    assert score(cfg, best, 0.58)[0] == result["best_fitness"]  # best.json is that gait


def test_the_start_stays_the_best_until_beaten_and_is_the_best_gait_file(tmp_path):
    cfg = cfg_with(**LOSSY)
    run = create_run(cfg, tmp_path / "run")
    run_evolution(run)
    start, metrics = score(cfg, start_gait(cfg), 0.58)
    rows = rows_of(run)
    state = load_checkpoint(find_latest(run))
    assert np.nanmax(state["fitness"]) < start  # no member beat it ...
    assert [r["best_is_start"] for r in rows] == [True] * 4
    assert [r["best_fitness"] for r in rows] == [start] * 4  # ... so it is the best
    assert rows[-1]["best_distance_m"] == metrics["distance_m"]
    doc = json.loads((run / "best.json").read_text())
    assert doc["meta"]["start_gait"] is True and doc["meta"]["metrics"] == metrics
    assert body(doc) == body(gait_to_dict(start_gait(cfg)))
    assert state["start"] == {"stage": 1, "fitness": start, "metrics": metrics}
    line = start_line(rows)
    assert f"the start gait scored {start:+.4f}, still the best at generation 3" in line


def test_a_curriculum_scores_each_stage_start_at_its_mass_and_resumes_exactly(tmp_path):
    cfg = cfg_with(stages=CURRICULUM)
    ref = create_run(cfg, tmp_path / "ref")
    run_evolution(ref)
    rows = rows_of(ref)
    stage1 = load_gait(ref / "best_stage1.json")
    start2, _ = score(cfg, stage1, 1.3)
    assert [r["start_fitness"] for r in rows if r["generation"] == 0] == [
        score(cfg, start_gait(cfg), 0.58)[0],
        start2,  # the stage-1 best, re-evaluated at 1.3 kg
    ]
    assert start2 != rows[1]["best_fitness"]  # it was scored at 0.58 kg there
    for stage in (1, 2):
        of = [r for r in rows if r["stage"] == stage]
        assert all(b["best_fitness"] >= a["best_fitness"] for a, b in zip(of, of[1:], strict=False))
        assert of[-1]["best_fitness"] >= of[0]["start_fitness"]
    # Killed after stage 1 (stage 2 scores its start on resume) or after stage 2's
    # generation 0 (the checkpoint holds it): either ends as the uninterrupted run.
    for stop, execution in (((1, 1), {"backend": "processes", "workers": 2}), ((2, 0), None)):
        run = create_run(cfg, tmp_path / f"stop{stop[0]}{stop[1]}")
        with pytest.raises(KeyboardInterrupt):
            run_evolution(run, progress_fn=stop_at(*stop))
        run_evolution(run, execution=execution)
        assert_same_run(ref, run)


@pytest.mark.parametrize("strategy", ["cmaes", "nsga2"])
def test_cmaes_and_nsga2_keep_the_start_as_their_best_and_resume_exactly(tmp_path, strategy):
    cfg = cfg_with(strategy=strategy, **LOSSY)
    ref = create_run(cfg, tmp_path / "ref")
    run_evolution(ref)
    start, _ = score(cfg, start_gait(cfg), 0.58)
    rows = rows_of(ref)
    assert rows[0]["start_fitness"] == start and rows[0]["num_evals"] == 9
    assert [r["best_fitness"] for r in rows] == [start] * 4
    assert json.loads((ref / "best.json").read_text())["meta"]["start_gait"] is True
    run = create_run(cfg, tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop_at(1, 1))
    run_evolution(run, execution={"workers": 1})
    assert_same_run(ref, run)


def test_a_robust_run_scores_its_start_on_every_generations_variants(tmp_path):
    cfg = cfg_with(robust={"trials": 2}, stages=[{"mass_kg": 0.58, "generations": 3}])
    run = create_run(cfg, tmp_path / "run")
    run_evolution(run)
    rows = rows_of(run)
    scores = [score(cfg, start_gait(cfg), 0.58, (cfg.seed, 0, g)) for g in range(3)]
    # Each generation's own variants, as the elites are scored again on them.
    assert [r["start_fitness"] for r in rows] == [f for f, _ in scores]
    assert len({f for f, _ in scores}) == 3  # three draws, three different scores
    assert scores[0][0] != score(cfg, start_gait(cfg), 0.58)[0]  # not the nominal robot's
    assert [r["evaluations"] for r in rows] == [9 * 2] * 3  # 8 members and the start
    assert load_checkpoint(find_latest(run))["start"]["metrics"] == scores[-1][1]
    for r, (f, _) in zip(rows, scores, strict=True):  # the best of its own generation
        assert r["best_fitness"] >= f and r["best_is_start"] == (r["best_fitness"] == f)
    line = start_line(rows)
    assert f"{scores[0][0]:+.4f} at generation 0, {scores[2][0]:+.4f} at generation 2" in line


@pytest.mark.parametrize("stop", [(1, 0), (1, 1)])
def test_a_robust_keep_start_run_resumes_exactly(tmp_path, stop):
    cfg = cfg_with(robust={"trials": 2}, stages=[{"mass_kg": 0.58, "generations": 3}], **LOSSY)
    ref = create_run(cfg, tmp_path / "ref")
    run_evolution(ref)
    assert all(r["best_is_start"] for r in rows_of(ref))  # the lossy genome: the start leads
    run = create_run(cfg, tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop_at(*stop))
    run_evolution(run, execution={"workers": 2})
    assert_same_run(ref, run)


def test_off_it_is_the_thesis_ga_unchanged(tmp_path):
    run = create_run(cfg_with(keep_start=False), tmp_path / "run")
    run_evolution(run)
    rows = rows_of(run)
    assert [r["num_evals"] for r in rows] == [8, 6, 6, 6]
    assert not any({"start_fitness", "best_is_start"} & set(r) for r in rows)
    assert "start" not in load_checkpoint(find_latest(run))
    assert start_line(rows) == ""


@pytest.mark.parametrize("keep", [True, False])
def test_a_checkpoint_whose_start_record_disagrees_with_the_config_is_refused(tmp_path, keep):
    run = create_run(cfg_with(keep_start=keep), tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop_at(1, 1))
    latest = find_latest(run)
    state = load_checkpoint(latest)
    if keep:
        del state["start"]  # lost: the stage would never be compared with its start
    else:
        state["start"] = {"stage": 1, "fitness": 9.0, "metrics": {}}  # a start it never had
    _, sha = read_config(run)
    save_checkpoint(run, state, sha)
    before = (run / "metrics.jsonl").read_bytes()
    with pytest.raises(CheckpointError, match="does not belong to this run.*start gait"):
        run_evolution(run)
    assert (run / "metrics.jsonl").read_bytes() == before and not (run / "best.json").exists()


def test_an_unfinished_runs_best_so_far_is_its_start_while_it_leads(tmp_path):
    cfg = cfg_with(**LOSSY)
    run = create_run(cfg, tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop_at(1, 1))
    data = load_run(run)
    entry = data.final
    assert entry.source == f"checkpoints/{find_latest(run).name}" and "start gait" in entry.label
    assert body(gait_to_dict(entry.gait)) == body(gait_to_dict(start_gait(cfg)))
    assert entry.logged == load_checkpoint(find_latest(run))["start"]["metrics"]


def test_the_progress_line_shows_the_start_score(tmp_path):
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps({**TINY, "stages": [{"mass_kg": 0.58, "generations": 2}]}))
    r = subprocess.run(
        [sys.executable, "-m", "evogait.cli", "evolve", str(path), "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    start = rows_of(tmp_path / "r")[0]["start_fitness"]
    lines = [x for x in r.stderr.splitlines() if x.startswith("stage ")]
    assert f"  start {start:+.3f}  " in lines[0]
    assert "start " not in lines[1].split("best")[1].split("dist")[0].replace("(start)", "")


def test_final_of_a_keep_start_run_matches_across_workers(tmp_path):
    a = create_run(cfg_with(workers=1, stages=CURRICULUM), tmp_path / "a")
    b = create_run(cfg_with(workers=2, stages=CURRICULUM), tmp_path / "b")
    run_evolution(a)
    run_evolution(b)
    assert_same_run(a, b)
    assert final(a)[0]["start"] == final(b)[0]["start"]
