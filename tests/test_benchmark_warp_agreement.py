"""benchmarks/warp_agreement.py on a tiny population: the contract's figures, and the
CPU's own noise floor, as JSON (Warp's CPU device)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))  # the script imports its neighbour
_spec = importlib.util.spec_from_file_location(
    "warp_agreement", ROOT / "benchmarks/warp_agreement.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

# 2 simulated seconds a rollout: what this checks is the script's rows and verdict.
TINY = ["--population", "4", "--duration", "2", "--device", "cpu", "--workers", "1", "--json"]


def test_the_contract_rows_and_verdict(capsys):
    rc = bench.main([*TINY, "--trials", "2"])
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"nominal_0.58", "nominal_1.7", "robust_k2_1.7", "pass"}
    for key in ("nominal_0.58", "nominal_1.7", "robust_k2_1.7"):
        row = out[key]
        assert row["n"] == 4 and row["device"] == "cpu" and row["deterministic"] is True
        assert -1.0 <= row["spearman"] <= 1.0 and 0.0 <= row["falls_agree"] <= 1.0
    assert out["pass"] is (rc == 0) and out["pass"] == all(
        bench.passes(out[k]) for k in out if k.startswith(("nominal", "robust"))
    )


def test_the_cpu_noise_floor_compares_the_cpu_with_itself(capsys):
    assert bench.main([*TINY, "--noise-floor"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = [out["cpu_noise_floor_0.58"], out["cpu_noise_floor_1.7"]]
    assert all(r["n"] == 4 and "deterministic" not in r for r in rows)
    assert all(0.0 <= r["falls_agree"] <= 1.0 for r in rows)
