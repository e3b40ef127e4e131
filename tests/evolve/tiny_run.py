"""The tiny run the runner and run-directory tests share (a few seconds on 2 cores), and
how two finished runs are compared."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.evolve.rundir import TIMING_KEYS

# 8 individuals, 1 cycle of a gait played 3x faster than the default, 4 generations.
TINY = {
    "name": "tiny",
    "population_size": 8,
    "num_elites": 2,
    "tournament_size": 3,
    "num_cycles": 1,
    "init": {"seconds_per_phase": 0.3},
    "stages": [{"mass_kg": 0.58, "generations": 4}],
}


def final(run: Path):
    """(newest checkpoint, best.json, log rows without timing) of a finished run."""
    state = load_checkpoint(find_latest(run))
    best = json.loads((run / "best.json").read_text())
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    return state, best, [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]


def assert_same_run(a: Path, b: Path) -> None:
    """Two runs ended bit-identically: population, fitness, metrics, best gait, log."""
    sa, ba, ra = final(a)
    sb, bb, rb = final(b)
    np.testing.assert_array_equal(sa["population"], sb["population"])
    np.testing.assert_array_equal(sa["fitness"], sb["fitness"])
    assert sa["metrics"] == sb["metrics"]
    assert ba == bb
    assert ra == rb


def interrupt_after_generation_1(run: Path) -> None:
    """Run ``run`` until Ctrl-C after its generation 1 (checkpoint s00_g000001 only)."""
    import pytest

    from evogait.evolve.runner import run_evolution

    def stop_after_gen_1(row: dict) -> None:
        if row["generation"] == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop_after_gen_1)
    assert find_latest(run).name == "s00_g000001.npz" and not (run / "best.json").exists()


def run_on_local_ray(run: Path) -> None:
    """Run ``run`` to its end on a real local Ray (2 actors) in a fresh process.

    ``evogait resume RUN --backend ray`` in a subprocess: Ray keeps its configuration
    per process, and the cluster test (tests/evaluate/test_ray_cluster.py) leaves this
    one's set for token authentication, which a new local instance then refuses."""
    cmd = [sys.executable, "-m", "evogait.cli", "resume", str(run), "--backend", "ray"]
    done = subprocess.run([*cmd, "--workers", "2"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
