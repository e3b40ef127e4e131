"""A run written before the modules it runs on moved still resumes to its own result.

data/moved_run was made by evogait at 2f53daf, the tree before the design step split
``evolve/config.py`` (``[search.repertoire]``, ``[search.period]``, ``[search.oscillator]``
now in their own modules), ``evolve/problem.py`` (the tick genome) and ``evolve/runner.py``
(the log row, the checkpoint checks): a repertoire (CMA-MAE) run of the oscillator genome
with the period gene, seeded with ``ready``, 8 gaits a generation for 3 generations at
1.7 kg, interrupted after generation 1 (its checkpoint kept). data/moved_best.json and
moved_metrics.jsonl are the same config's uninterrupted run by that same old code.
Config, checkpoint and gait files hold names and plain data, never module paths, so the
move needs no alias table; this test is what says so.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.evolve.rundir import TIMING_KEYS, RunDirError, read_config
from evogait.evolve.runner import run_evolution
from same_numbers import assert_same_numbers

DATA = Path(__file__).parent / "data"


def rows(path: Path) -> list[dict]:
    out = [json.loads(x) for x in path.read_text().splitlines() if x]
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in out]


def test_the_old_config_reads_as_the_run_it_was():
    cfg, _ = read_config(DATA / "moved_run")
    assert (cfg.search.strategy, cfg.search.representation) == ("repertoire", "oscillator")
    assert cfg.search.period.evolve and tuple(cfg.search.repertoire.cells) == (8, 6)
    state = load_checkpoint(find_latest(DATA / "moved_run"))
    assert (state["stage"], state["generation"]) == (0, 1)


def test_the_run_keeps_the_speed_cap_it_evolved_with_whatever_the_default(tmp_path):
    """Its config.json holds ``speed_cap = 300`` (the default of its code); a
    ``[search.period]`` written without it is refused, never given today's default."""
    raw = json.loads((DATA / "moved_run" / "config.json").read_text())
    assert raw["search"]["period"]["speed_cap"] == 300
    cfg, _ = read_config(DATA / "moved_run")
    assert cfg.search.period.evolve and cfg.search.period.speed_cap == 300
    run = tmp_path / "run"
    shutil.copytree(DATA / "moved_run", run)
    del raw["search"]["period"]["speed_cap"]
    (run / "config.json").write_text(json.dumps(raw))
    with pytest.raises(RunDirError, match=r"no search\.period\.speed_cap"):
        read_config(run)


def test_a_run_of_moved_modules_resumes_to_the_result_the_old_code_finished_with(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(DATA / "moved_run", run)
    run_evolution(run, warn_fn=lambda line: (_ for _ in ()).throw(AssertionError(line)))
    best = json.loads((run / "best.json").read_text())
    assert_same_numbers(best, json.loads((DATA / "moved_best.json").read_text()))
    assert_same_numbers(rows(run / "metrics.jsonl"), rows(DATA / "moved_metrics.jsonl"))
