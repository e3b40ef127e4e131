"""Run directories written before the design step (issue 10) still read, resume and report.

data/legacy_run was made by evogait at 64d00a8 (flat config.json, v2 checkpoints) from
tests/regression/data/curriculum.json and cut back to the end of its first stage;
data/legacy_best.json and legacy_metrics.jsonl are that run's own finished results.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from evogait.evolve.checkpoint import latest_intact
from evogait.evolve.config import ADDED_FIELDS, OLD_SPEED_CAP, migrate_config
from evogait.evolve.rundir import TIMING_KEYS, config_sha256, read_config
from evogait.evolve.runner import run_evolution
from same_numbers import assert_same_numbers

DATA = Path(__file__).parent / "data"


def test_an_old_flat_config_reads_with_its_digest_as_written():
    raw = json.loads((DATA / "legacy_run" / "config.json").read_text())
    assert not set(ADDED_FIELDS) & set(raw)  # it predates these fields
    cfg, sha = read_config(DATA / "legacy_run")
    assert sha == config_sha256(raw)
    assert (cfg.search.strategy, cfg.search.representation) == ("thesis_ga", "matrix")
    assert cfg.simulation.robot == "bioloid-a"  # the only robot evogait 0.2 had
    # Every field as written ends up in its section, unchanged.
    assert cfg.model_dump(mode="json") == migrate_config(raw)
    assert cfg.search.population_size == raw["population_size"]
    assert cfg.evaluation.workers == raw["workers"]
    # Before [search.period]: a fixed period, and the speed cap of its code, not today's.
    assert not cfg.search.period.evolve and cfg.search.period.speed_cap == OLD_SPEED_CAP == 300
    _, state = latest_intact(DATA / "legacy_run", sha)  # its checkpoint belongs to it
    assert state["config_sha256"] == sha


def test_an_old_run_resumes_to_the_result_it_would_have_had(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(DATA / "legacy_run", run)
    run_evolution(run, warn_fn=lambda line: (_ for _ in ()).throw(AssertionError(line)))
    # Made on another CPU: the same results up to its last bits (tests/same_numbers.py).
    best = json.loads((run / "best.json").read_text())
    assert_same_numbers(best, json.loads((DATA / "legacy_best.json").read_text()))

    def rows(path):
        out = [json.loads(x) for x in path.read_text().splitlines() if x]
        return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in out]

    assert_same_numbers(rows(run / "metrics.jsonl"), rows(DATA / "legacy_metrics.jsonl"))
