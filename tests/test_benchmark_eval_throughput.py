"""benchmarks/eval_throughput.py --backend warp, for real on Warp's CPU device, tiny settings.

One subprocess (batches of 2 and 4 worlds, 2 simulated s a rollout, K = 2, a CPU sample
of 2): the JSON
has every workload, batch and projection, its rates are positive, finite and follow from
its own walls and step counts, and the projected hours follow from the reported rates.
The threads path of the script (the default) is not run here: it is the same as before.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco_warp")

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/eval_throughput.py"
_spec = importlib.util.spec_from_file_location("eval_throughput", SCRIPT)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

SIZES, K = (2, 4), 2
ARGS = ["--backend", "warp", "--device", "cpu", "--batch-sizes", ",".join(map(str, SIZES))]
ARGS += ["--duration", "2", "--trials", str(K), "--cpu-sample", "2", "--repeats", "1", "--json"]


@pytest.fixture(scope="module")
def result() -> dict:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), *ARGS], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9)


def check_rates(row: dict, candidates: int, trials: int, full_steps: int) -> None:
    assert row["candidates"] == candidates and row["trials"] == trials
    rollouts = candidates * max(trials, 1)
    assert row["rollouts"] == rollouts
    for key in ("wall_s", "sim_steps", "evals_per_s", "steps_per_s"):
        assert math.isfinite(row[key]) and row[key] > 0, (key, row)
    assert close(row["evals_per_s"], rollouts / row["wall_s"])
    assert close(row["steps_per_s"], row["sim_steps"] / row["wall_s"])
    # every rollout runs at least its settle phase, and at most the whole cycle
    # Steps per rollout: at most its full length (equal when none fell; float rounding).
    per = row["steps_per_s"] / row["evals_per_s"]
    assert 100 <= per <= full_steps * (1 + 1e-9)
    assert 0 <= row["num_fell"] <= rollouts


def test_structure_and_rates(result):
    assert result["backend"] == "warp" and result["device"] == "cpu"
    assert result["device_is_cpu"] is True
    assert result["batch_sizes"] == list(SIZES) and result["trials"] == K
    assert result["duration_s"] == 2.0 and result["repeats"] == 1 and result["cpu_sample"] == 2
    assert result["compile_s"] > 0
    for name, mass in (("light", 0.58), ("heavy", 1.7)):
        res = result[name]
        assert res["mass_kg"] == mass and res["warmup_s"] > 0
        full = res["full_steps_per_eval"]
        # settle 1 s plus 2 s of the original gait at 2.5 ms, and the closing step
        assert result["sim_dt_s"] == 0.0025 and full == 400 + 800 + 1
        check_rates(res["cpu"], 2, 0, full)
        check_rates(res["cpu_robust"], 1, K, full)
        assert [r["batch"] for r in res["warp"]] == list(SIZES)
        assert [r["batch"] for r in res["warp_robust"]] == list(SIZES)  # batch // K * K
        for row in res["warp"]:
            check_rates(row, row["batch"], 0, full)
            assert close(row["ratio_vs_cpu"], row["evals_per_s"] / res["cpu"]["evals_per_s"])
        for row in res["warp_robust"]:
            check_rates(row, row["batch"] // K, K, full)
            ratio = row["evals_per_s"] / res["cpu_robust"]["evals_per_s"]
            assert close(row["ratio_vs_cpu"], ratio)


def test_projections_follow_from_the_rates(result):
    evals = result["thesis_experiment_evals"]
    assert evals == bench.THESIS_EVALS == 100 + 999 * 90
    light, proj = result["light"], result["projection"]
    assert proj["workload"] == "light" and proj["robust"]["trials"] == K
    cases = (
        (proj["nominal"], light["warp"], light["cpu"], evals, 100),
        (proj["robust"], light["warp_robust"], light["cpu_robust"], evals * K, 100 * K),
    )
    for p, rows, cpu, rollouts, thesis_batch in cases:
        assert p["rollouts"] == rollouts and p["min_batch"] == thesis_batch
        for key in ("warp_best", "warp_thesis_batch", "cpu_threads"):
            assert close(p[key]["hours"], rollouts / p[key]["evals_per_s"] / 3600), key
        assert close(p["cpu_threads"]["evals_per_s"], cpu["evals_per_s"])
        # no batch >= the thesis batch was measured: the best of all of them
        best = max(rows, key=lambda r: r["evals_per_s"])
        assert p["warp_best"]["batch"] == best["batch"]
        assert p["warp_best"]["batches_considered"] == list(SIZES)
        assert close(p["warp_best"]["evals_per_s"], best["evals_per_s"])
        # the thesis batch is above every measured one: the nearest (largest) measured
        assert p["warp_thesis_batch"]["batch"] == thesis_batch
        assert p["warp_thesis_batch"]["method"] == f"nearest measured batch size {SIZES[-1]}"
        assert close(p["warp_thesis_batch"]["evals_per_s"], rows[-1]["evals_per_s"])


def test_at_batch_interpolates_in_log_batch():
    rows = [{"batch": 64, "evals_per_s": 10.0}, {"batch": 256, "evals_per_s": 30.0}]
    mid = bench.at_batch(rows, 128)  # halfway in log2: 6 -> 7 -> 8
    assert mid["method"] == "interpolated (log batch) between 64 and 256"
    assert close(mid["evals_per_s"], 20.0)
    assert bench.at_batch(rows, 64) == {"method": "measured 64", "evals_per_s": 10.0}
    assert bench.at_batch(rows, 8192)["method"] == "nearest measured batch size 256"
    assert bench.at_batch([], 100) is None


def test_batch_population_tiles_past_the_largest_population():
    spec, genomes = bench.batch_population(bench.MAX_POPULATION_SIZE + 3, heavy=False)
    assert genomes.shape[0] == bench.MAX_POPULATION_SIZE + 3
    _, first = bench.population(bench.MAX_POPULATION_SIZE, heavy=False)
    assert (genomes[: len(first)] == first).all()
    assert not (genomes[len(first) + 1] == first[1]).all()  # another seed's copies
    robust = bench.robust_spec(spec, K)
    assert robust.num_trials == K and robust.variant_key == (0, 0, 0)
