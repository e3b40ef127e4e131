"""Robust runs: fitness over K variants, as computed by hand, on every backend, resumed."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from tiny_run import TINY, assert_same_run, interrupt_after_generation_1

from evogait.evaluate.base import evaluate_genomes
from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.evolve.config import ConfigError, migrate_config, missing_fields, parse_config
from evogait.evolve.problem import TickMatrix, run_eval_spec, start_gait
from evogait.evolve.rundir import config_sha256, read_config
from evogait.evolve.runner import RunDirError, create_run, run_evolution
from evogait.robust.aggregate import aggregate_fitness
from evogait.robust.sampler import variants
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator

ROBUST = {"trials": 3, "aggregate": "cvar", "level": 0.5, "fall_rate": 0.1}
# Wide floor and torque ranges: the variants differ enough to matter, and weak servos
# make some gaits fall on some variants (so the fall-rate term takes part).
RANGES = {"floor_friction": [0.3, 1.1], "stall_torque_scale": [0.1, 0.3]}


def robust_cfg(generations: int = 3, **kw):
    stages = [{"mass_kg": 0.58, "generations": generations}]
    return parse_config({**TINY, "stages": stages, "robust": ROBUST, "randomise": RANGES, **kw})


def _by_hand(cfg, genomes: np.ndarray, key: tuple[int, int, int], mass_kg: float):
    """Per-variant fitness (n, K) and falls, one gait and one variant at a time."""
    problem = TickMatrix(start_gait(cfg), cfg.search.num_timestamps)
    scenario = run_eval_spec(cfg).scenario(mass_kg)
    robots = variants(key, cfg.robust.trials, cfg.randomise, scenario.robot)
    values = np.empty((len(genomes), len(robots)))
    fell = np.empty(values.shape, dtype=bool)
    with Simulator(1) as sim:
        for i, genome in enumerate(genomes):
            for k, robot in enumerate(robots):
                (s,) = simulate_and_score(
                    sim, [problem.decode(genome)], replace(scenario, robot=robot),
                    cfg.fitness, cfg.search.num_timestamps,
                )  # fmt: skip
                values[i, k], fell[i, k] = s.fitness, s.metrics["fell"]
    return values, fell


def test_a_runs_fitness_is_the_aggregate_of_its_variants_simulated_by_hand(tmp_path):
    cfg = robust_cfg(generations=2)
    run = create_run(cfg, tmp_path / "run")
    run_evolution(run)
    state = load_checkpoint(find_latest(run))
    assert (state["stage"], state["generation"]) == (0, 1)
    pop = state["population"][:4]  # elites and children alike were scored on (seed, 0, 1)
    values, fell = _by_hand(cfg, pop, (cfg.seed, 0, 1), 0.58)
    expected = aggregate_fitness(values, fell, cfg.robust)
    np.testing.assert_array_equal(state["fitness"][:4], expected)
    for i, m in enumerate(state["metrics"][:4]):
        assert m["trials"] == 3 and m["fall_rate"] == fell[i].mean()
        assert m["trial_fitness"] == [v if np.isfinite(v) else None for v in values[i]]
    # The variants are not the nominal robot: robust fitness is not the nominal one.
    spec = run_eval_spec(cfg, TickMatrix(start_gait(cfg), cfg.search.num_timestamps))
    with Simulator(1) as sim:
        nominal, _ = evaluate_genomes(sim, spec, pop, 0.58)  # no variant_key: nominal
        robust, metrics = evaluate_genomes(sim, replace(spec, variant_key=(0, 0, 1)), pop, 0.58)
    np.testing.assert_array_equal(robust, expected)
    assert not np.array_equal(nominal, robust)
    json.dumps(metrics, allow_nan=False)


def test_the_log_counts_k_rollouts_per_individual(tmp_path):
    run = create_run(robust_cfg(generations=2), tmp_path / "run")
    run_evolution(run)
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    # Elites are scored again on each generation's new variants: all 8, 3 rollouts each
    # And the start gait (search.keep_start), on each generation's variants likewise.
    assert [(r["num_evals"], r["trials"], r["evaluations"]) for r in rows] == [
        (9, 3, 27),
        (9, 3, 27),
    ]
    for r in rows:
        assert r["evals_per_s"] == pytest.approx(r["evaluations"] / r["wall_s"])


def test_same_robust_result_on_threads_processes_and_any_worker_count(tmp_path):
    runs = {}
    for backend, workers in (("threads", 1), ("threads", 2), ("processes", 2)):
        cfg = robust_cfg(generations=2, backend=backend, workers=workers)
        runs[backend, workers] = run = create_run(cfg, tmp_path / f"{backend}{workers}")
        run_evolution(run)
    assert_same_run(runs["threads", 1], runs["threads", 2])
    assert_same_run(runs["threads", 1], runs["processes", 2])


def test_interrupted_robust_run_resumes_to_the_uninterrupted_result(tmp_path):
    ref = create_run(robust_cfg(), tmp_path / "ref")
    run_evolution(ref)
    run = create_run(robust_cfg(), tmp_path / "run")
    interrupt_after_generation_1(run)
    run_evolution(run)
    assert_same_run(ref, run)


def error(data) -> str:
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    assert "\n" not in str(info.value)
    return str(info.value)


def test_robust_config_errors_are_one_line_naming_the_key():
    assert error({"robust": {"level": 0}}).startswith("config: robust.level: ")
    assert error({"robust": {"level": 1.01}}).startswith("config: robust.level: ")
    assert error({"robust": {"trials": 257}}).startswith("config: robust.trials: ")
    assert error({"robust": {"trials": "3"}}).startswith("config: robust.trials: ")
    assert error({"robust": {"aggregate": "median"}}).startswith("config: robust.aggregate: ")
    assert error({"robust": {"fall_rate": -1.0}}).startswith("config: robust.fall_rate: ")
    assert error({"robust": {"K": 3}}) == "config: robust.K: unknown key"
    assert error({"randomise": {"mass": [1, 2]}}) == "config: randomise.mass: unknown key"
    assert error({"randomise": {"mass_scale": [1.2, 1.0]}}).startswith(
        "config: randomise.mass_scale: lo must not exceed hi"
    )
    heavy = {"robust": {"trials": 2}, "randomise": {"mass_scale": [1.0, 4.0]},
             "stages": [{"mass_kg": 3.0, "generations": 1}]}  # fmt: skip
    assert error(heavy).startswith("config: randomise.mass_scale 4 of the 3 kg stage gives 12 kg")
    assert parse_config({**heavy, "robust": {"trials": 0}}).robust.trials == 0  # off: unused


def test_configs_and_run_dirs_without_the_sections_are_nominal(tmp_path):
    cfg = parse_config(TINY)
    assert cfg.robust.trials == 0 and cfg.randomise == parse_config({}).randomise
    run = create_run(cfg, tmp_path / "old")
    data = json.loads((run / "config.json").read_text())
    del data["robust"], data["randomise"]  # as written before the sections existed
    (run / "config.json").write_text(json.dumps(data))
    read, sha = read_config(run)
    assert read == cfg and sha == config_sha256(data)  # the digest of the file as written
    # A robust run's ranges decide its result: without them it is refused.
    data["robust"] = {**cfg.robust.model_dump(), "trials": 2}
    assert missing_fields(migrate_config(data)) == ["randomise"]
    (run / "config.json").write_text(json.dumps(data))
    with pytest.raises(RunDirError, match=r"older evogait \(no randomise\)"):
        read_config(run)


def test_both_sections_are_part_of_the_config_digest():
    base = parse_config(TINY).model_dump(mode="json")
    sha = config_sha256(base)
    for section, change in (
        ("robust", {"trials": 2}),
        ("robust", {"aggregate": "worst"}),
        ("randomise", {"floor_friction": [0.5, 0.6]}),
    ):
        changed = {**base, section: {**base[section], **change}}
        assert config_sha256(changed) != sha, (section, change)
    assert config_sha256({**base, "evaluation": {"workers": 1}}) == sha
