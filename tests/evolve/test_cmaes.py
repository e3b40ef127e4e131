"""CMA-ES (pycma) as a strategy: runs and logs, resumes bit-identically, data-only state."""

from __future__ import annotations

import json
import re
import zipfile
from importlib.util import find_spec

import numpy as np
import pytest
from tiny_run import TINY, assert_same_run, interrupt_after_generation_1, run_on_local_ray

from evogait.evolve.checkpoint import find_latest, list_checkpoints, load_checkpoint
from evogait.evolve.cmaes import CMAES, PENALTY, cma_values
from evogait.evolve.config import ConfigError, parse_config
from evogait.evolve.runner import create_run, run_evolution

CMA = {**TINY, "strategy": "cmaes", "stages": [{"mass_kg": 0.58, "generations": 4}]}
BASE = np.tile(np.linspace(400.0, 600.0, 8), (3, 1))  # (M=3, T=8)


def cfg_with(**kw):
    return parse_config({**CMA, **kw})


def rows_of(run):
    return [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]


def _generations(strategy, state, n, seed=0):
    """n ask/tell turns on a made-up fitness (one -inf each turn); the asked genomes."""
    asked = []
    for g in range(n):
        genomes, state = strategy.ask(np.random.default_rng([seed, 0, g]), state)
        fit = -np.abs(genomes - 450.0).mean(axis=(1, 2))
        fit[g % len(fit)] = -np.inf
        state = strategy.tell(genomes, fit, [{"g": g}] * len(fit), state)
        asked.append(genomes)
    return asked, state


def test_replayed_state_asks_bit_identically_and_keeps_numpy_global_state():
    cfg = cfg_with(population_size=6).search
    strategy = CMAES(cfg)
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    asked, state = _generations(strategy, strategy.init(strategy.initial_population(None, BASE)), 3)
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # global state untouched
    assert state.history.shape == (3, 6) and state.seed > 0
    assert all((a >= 0).all() and (a <= 1023).all() for a in asked)
    again, _ = _generations(strategy, state, 2, seed=9)
    back = type(state).from_dict(state.as_dict())  # as a checkpoint stores it
    fresh = CMAES(cfg)  # no live pycma object: replays the history
    replayed, _ = _generations(fresh, back, 2, seed=9)
    for a, b in zip(again, replayed, strict=True):
        np.testing.assert_array_equal(a, b)
    # Same seed, same draws; another run seed, another CMA sampler.
    other, _ = _generations(CMAES(cfg), strategy.init(np.stack([BASE] * 6)), 1, seed=1)
    assert not np.array_equal(other[0], asked[0])
    assert cma_values(np.array([0.5, -np.inf, np.nan])) == [-0.5, PENALTY, PENALTY]


def test_a_tiny_cmaes_run_logs_each_generations_best(tmp_path):
    # CMA's own generations (the start gait kept beside them: tests/evolve/test_keep_start.py).
    run = create_run(cfg_with(keep_start=False), tmp_path / "a")
    run_evolution(run)
    rows = rows_of(run)
    assert [r["num_evals"] for r in rows] == [8, 8, 8, 8]
    for path in list_checkpoints(run):
        state = load_checkpoint(path)
        g = state["generation"]
        finite = state["fitness"][np.isfinite(state["fitness"])]
        assert rows[g]["best_fitness"] == float(finite.max())
        assert rows[g]["worst_fitness"] == float(finite.min())
        assert state["strategy_state"]["history"].shape == (g + 1, 8)
        np.testing.assert_array_equal(state["strategy_state"]["history"][-1], state["fitness"])
        with zipfile.ZipFile(path) as z:  # data only: every member loads without pickle
            for name in z.namelist():
                np.load(z.open(name), allow_pickle=False)
    best = json.loads((run / "best.json").read_text())
    assert best["meta"]["metrics"]["distance_m"] == rows[-1]["best_distance_m"]


def test_interrupted_and_resumed_equals_uninterrupted_on_any_backend(tmp_path, monkeypatch):
    ref = create_run(cfg_with(), tmp_path / "ref")
    run_evolution(ref)
    two = create_run(cfg_with(workers=2), tmp_path / "threads2")
    run_evolution(two)
    assert_same_run(ref, two)
    run = create_run(cfg_with(), tmp_path / "run")
    interrupt_after_generation_1(run)
    replays = []
    replay = CMAES.replay
    monkeypatch.setattr(CMAES, "replay", lambda self, st: replays.append(1) or replay(self, st))
    run_evolution(run, execution={"backend": "processes", "workers": 2})
    assert replays == [1]  # rebuilt once from the checkpoint, then the live object
    assert_same_run(ref, run)
    a, b = load_checkpoint(find_latest(ref)), load_checkpoint(find_latest(run))
    for key in ("mean", "seed", "history"):
        np.testing.assert_array_equal(a["strategy_state"][key], b["strategy_state"][key])
    if find_spec("ray") is not None:  # a real local Ray, started by the evaluator
        on_ray = create_run(cfg_with(), tmp_path / "ray")
        run_on_local_ray(on_ray)
        assert_same_run(ref, on_ray)
        rows = [json.loads(x) for x in (on_ray / "metrics.jsonl").read_text().splitlines()]
        assert {r["backend"] for r in rows} == {"ray"}


def test_each_stage_restarts_cma_from_the_last_stages_best(tmp_path):
    stages = [{"mass_kg": 0.58, "generations": 2}, {"mass_kg": 1.3, "generations": 2}]
    run = create_run(cfg_with(stages=stages), tmp_path / "c")
    run_evolution(run)
    ckpts = {p.name: load_checkpoint(p) for p in list_checkpoints(run)}
    end1, start2 = ckpts["s00_g000001.npz"], ckpts["s01_g000000.npz"]
    best1 = end1["population"][int(np.argmax(end1["fitness"]))]
    np.testing.assert_array_equal(start2["strategy_state"]["mean"], best1)
    assert start2["strategy_state"]["history"].shape == (1, 8)  # only this stage's history
    assert start2["strategy_state"]["seed"] != end1["strategy_state"]["seed"]
    assert json.loads((run / "best_stage2.json").read_text())["meta"]["mass_kg"] == 1.3


@pytest.mark.parametrize(
    "change, key",
    [
        ({"cmaes": {"sigma0": 0}}, "cmaes.sigma0"),
        ({"cmaes": {"sigma0": 2.0}}, "cmaes.sigma0"),
        ({"cmaes": {"sigma": 0.1}}, "cmaes.sigma"),
    ],
)
def test_bad_cmaes_configs_are_one_line(change, key):
    with pytest.raises(ConfigError, match=re.escape(key)) as exc:
        cfg_with(**change)
    assert "\n" not in str(exc.value)


def test_the_thesis_ga_config_is_unchanged_and_old_run_configs_still_read():
    ga = parse_config(TINY)
    assert ga.search.strategy == "thesis_ga" and ga.search.cmaes.sigma0 == 0.003
    with pytest.raises(ConfigError, match="num_elites"):
        parse_config({**TINY, "num_elites": 8})
    assert cfg_with(num_elites=8).search.strategy == "cmaes"  # GA operators not checked
