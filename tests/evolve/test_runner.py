"""Evolution runs: config validation, fitness, determinism, curriculum, kill and resume."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from tiny_run import TINY, assert_same_run, interrupt_after_generation_1

from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.evolve.config import ConfigError, FitnessConfig, parse_config
from evogait.evolve.runner import RunDirError, create_run, run_evolution
from evogait.fitness import fitness_of


def cfg_with(**kw):
    return parse_config({**TINY, **kw})


def evolve_cli(*args, **popen):
    return [sys.executable, "-m", "evogait.cli", *args]


def test_fitness_is_the_thesis_sum():
    m = {
        "straightness_m": 0.5, "distance_m": 0.6, "fall_penalty_m": 0.277, "abs_m": 0.2,
        "zmp_error_m": 0.02, "energy_j": 10.0, "unstable": False,
    }  # fmt: skip
    assert fitness_of(m, 0.1, FitnessConfig()) == pytest.approx(0.5 - 0.277)
    w = FitnessConfig(abs=1.0, zmp_error=2.0, energy=0.01, cycle_continuity=0.5)
    assert fitness_of(m, 0.1, w) == pytest.approx(0.5 - 0.277 - 0.2 - 0.04 - 0.1 - 0.05)
    assert fitness_of(m, 0.1, FitnessConfig(distance="euclidean", fall=0)) == pytest.approx(0.6)
    assert fitness_of({**m, "unstable": True}, 0.1, FitnessConfig()) == float("-inf")


@pytest.mark.parametrize(
    "change, key",
    [
        ({"populaton_size": 10}, "populaton_size"),
        ({"population_size": "many"}, "population_size"),
        ({"num_elites": 8}, "num_elites"),
        ({"mutation_rate": 1.5}, "mutation_rate"),
        ({"mutation_rate": -0.1}, "mutation_rate"),
        ({"tournament_size": 9}, "tournament_size"),
        ({"stages": [{"mass_kg": 0, "generations": 3}]}, "stages[0].mass_kg"),
        ({"stages": [{"mass_kg": -1.3, "generations": 3}]}, "stages[0].mass_kg"),
        ({"fitness": {"abs": 1, "sway": 2}}, "fitness.sway"),
    ],
)
def test_bad_configs_name_the_key(change, key):
    with pytest.raises(ConfigError, match=re.escape(key)):
        parse_config({**TINY, **change})


def test_bad_config_through_the_cli_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("population_size = 10\nnum_elites = 10\n")
    out = tmp_path / "run"
    r = subprocess.run(
        evolve_cli("evolve", str(bad), "--out", str(out)),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "num_elites" in r.stderr
    assert not out.exists()
    missing = tmp_path / "missing_gait.toml"
    missing.write_text('[init]\ngait = "nowhere.json"\n')
    r = subprocess.run(
        evolve_cli("evolve", str(missing), "--out", str(out)),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "nowhere.json" in r.stderr and not out.exists()


def test_existing_run_dir_is_never_overwritten(tmp_path):
    (tmp_path / "keep.txt").write_text("precious")
    with pytest.raises(RunDirError, match="not empty"):
        create_run(cfg_with(), tmp_path)
    r = subprocess.run(
        evolve_cli("evolve", "--out", str(tmp_path)), capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and (tmp_path / "keep.txt").read_text() == "precious"


def test_resume_refuses_non_runs_and_corrupt_checkpoints(tmp_path):
    r = subprocess.run(
        evolve_cli("resume", str(tmp_path)), capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "not an evogait run" in r.stderr
    run = create_run(cfg_with(), tmp_path / "run")
    (run / "checkpoints").mkdir()
    bad = run / "checkpoints" / "s00_g000002.npz"
    bad.write_bytes(b"PK\x03\x04garbage")
    before = sorted((p.name, p.read_bytes()) for p in run.rglob("*") if p.is_file())
    r = subprocess.run(evolve_cli("resume", str(run)), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "no intact checkpoint" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert sorted((p.name, p.read_bytes()) for p in run.rglob("*") if p.is_file()) == before


def test_elites_are_not_reevaluated_and_the_ga_improves(tmp_path):
    run = create_run(cfg_with(), tmp_path / "a")
    run_evolution(run)
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    # Generation 0: the 8 members and the start gait (search.keep_start, on by default).
    assert [r["num_evals"] for r in rows] == [9, 6, 6, 6]
    best = [r["best_fitness"] for r in rows]
    assert all(b2 >= b1 for b1, b2 in zip(best, best[1:], strict=False))  # elitism: never worse
    assert (run / "best_stage1.json").read_text() == (run / "best.json").read_text()


def test_same_result_for_any_worker_count(tmp_path):
    a = create_run(cfg_with(workers=1), tmp_path / "a")
    b = create_run(cfg_with(workers=2), tmp_path / "b")
    run_evolution(a)
    run_evolution(b)
    assert_same_run(a, b)


def test_curriculum_starts_each_stage_from_the_last_population(tmp_path):
    cfg = cfg_with(stages=[{"mass_kg": 0.58, "generations": 2}, {"mass_kg": 1.3, "generations": 2}])
    run = create_run(cfg, tmp_path / "c")
    run_evolution(run)
    ckpts = sorted((run / "checkpoints").iterdir())
    end1 = load_checkpoint([p for p in ckpts if p.name == "s00_g000001.npz"][0])
    start2 = load_checkpoint([p for p in ckpts if p.name == "s01_g000000.npz"][0])
    np.testing.assert_array_equal(end1["population"], start2["population"])
    assert json.loads((run / "best_stage2.json").read_text())["meta"]["mass_kg"] == 1.3
    assert (run / "best_stage1.json").exists() and (run / "best.json").exists()


def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path):
    stages = [{"mass_kg": 0.58, "generations": 4}, {"mass_kg": 1.3, "generations": 3}]
    cfg = {**TINY, "stages": stages}
    (tmp_path / "cfg.json").write_text(json.dumps(cfg))
    ref = tmp_path / "ref"
    subprocess.run(
        evolve_cli("evolve", str(tmp_path / "cfg.json"), "--out", str(ref)),
        check=True,
        capture_output=True,
        timeout=300,
    )
    run = tmp_path / "killed"
    proc = subprocess.Popen(
        evolve_cli("evolve", str(tmp_path / "cfg.json"), "--out", str(run)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        latest = find_latest(run) if run.exists() else None
        if latest is not None and latest.name >= "s00_g000002.npz":
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed_at = find_latest(run).name
    assert not (run / "best.json").exists(), "the kill came too late to test anything"
    r = subprocess.run(evolve_cli("resume", str(run)), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert killed_at < find_latest(run).name
    assert_same_run(ref, run)


def test_init_from_an_earlier_runs_final_population(tmp_path):
    first = create_run(cfg_with(stages=[{"mass_kg": 0.58, "generations": 2}]), tmp_path / "a")
    run_evolution(first)
    earlier = load_checkpoint(find_latest(first))
    order = np.argsort(-earlier["fitness"], kind="stable")
    cfg = cfg_with(
        init={"source": "population", "population": str(first), "seconds_per_phase": 0.3},
        stages=[{"mass_kg": 1.3, "generations": 1}],
    )
    second = create_run(cfg, tmp_path / "b")
    run_evolution(second)
    start = load_checkpoint(find_latest(second))
    np.testing.assert_array_equal(start["population"], earlier["population"][order])
    with pytest.raises(ConfigError, match="not an evogait run directory"):
        create_run(
            cfg_with(init={"source": "population", "population": str(tmp_path)}), tmp_path / "c"
        )
    fresh = create_run(cfg_with(), tmp_path / "fresh")  # a run with no checkpoint yet
    with pytest.raises(ConfigError, match="no checkpoint"):
        cfg = cfg_with(init={"source": "population", "population": str(fresh)})
        create_run(cfg, tmp_path / "d")
    assert not (tmp_path / "c").exists() and not (tmp_path / "d").exists()


def test_processes_backend_gives_the_threads_result(tmp_path):
    a = create_run(cfg_with(backend="threads"), tmp_path / "threads")
    b = create_run(cfg_with(backend="processes", workers=2), tmp_path / "processes")
    run_evolution(a)
    run_evolution(b)
    assert_same_run(a, b)
    rows = [json.loads(x) for x in (b / "metrics.jsonl").read_text().splitlines()]
    assert {r["backend"] for r in rows} == {"processes"}


def test_interrupted_on_threads_resumed_on_processes_equals_uninterrupted(tmp_path):
    ref = create_run(cfg_with(), tmp_path / "ref")
    run_evolution(ref)
    run = create_run(cfg_with(), tmp_path / "run")
    interrupt_after_generation_1(run)
    run_evolution(run, execution={"backend": "processes", "workers": 2})
    assert_same_run(ref, run)


def test_a_config_json_without_every_field_is_refused(tmp_path):
    run = create_run(cfg_with(), tmp_path / "old")
    data = json.loads((run / "config.json").read_text())
    del data["simulation"]["sim_dt"]  # as written by an evogait that had no such field
    (run / "config.json").write_text(json.dumps(data))
    with pytest.raises(RunDirError, match=r"older evogait \(no simulation\.sim_dt\)"):
        run_evolution(run)


def test_a_run_whose_evaluations_would_last_hours_is_refused_before_writing(tmp_path):
    slow = {**TINY, "num_cycles": 1000, "init": {"seconds_per_phase": 0.86}}  # 1000 x 11.8 s
    with pytest.raises(ConfigError, match=r"num_cycles: 1000 cycles .* at most 3600 s"):
        create_run(parse_config(slow), tmp_path / "slow")
    assert not (tmp_path / "slow").exists()
