"""benchmarks/field_ablation.py: the field ranges with one part taken out, per gait.

Each row's ranges are the field ranges with exactly its part set back to the defaults
(or, for "latency common", the per-servo latencies made one common draw over the same
17.4-50.2 ms); a row's numbers are those of ``robustness`` on those ranges; the changes
are against the gait's own full field row.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from evogait.gait import load_gait
from evogait.robot.params import RobotParams
from evogait.robust import RandomiseConfig
from evogait.robust.config import resolve_ranges
from evogait.robust.robustness import robustness

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/field_ablation.py"


def _module():
    spec = importlib.util.spec_from_file_location("field_ablation", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(SCRIPT), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_each_row_takes_out_its_part_and_nothing_else():
    fa = _module()
    field, default = resolve_ranges("field"), RandomiseConfig()
    for name, update in fa.ABLATIONS.items():
        r = fa.ranges_for(name)
        for key, value in field.model_dump().items():
            expected = update.get(key, value)
            assert getattr(r, key) == tuple(expected), (name, key)
        for key in update:
            if name != "latency common":
                assert getattr(r, key) == getattr(default, key), (name, key)
    common = fa.ranges_for("latency common")
    assert common.servo_latency_s == (0.0, 0.0)
    assert common.latency_s[0] == pytest.approx(0.0174)
    assert common.latency_s[1] == pytest.approx(0.0174 + 0.0328)  # 50.2 ms, field's widest
    assert fa.ranges_for("all per-servo").servo_zero_offset_ticks == (0.0, 0.0)
    assert fa.ranges_for("field") == field


def test_rows_are_robustness_numbers_and_changes_against_field():
    proc = _run("--trials", "2", "--duration", "0.7", "--workers", "1", "--only",
                "servo zero", "--json", "fast")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    field_row, zero_row = json.loads(proc.stdout)
    assert (field_row["without"], zero_row["without"]) == ("field", "servo zero")
    assert field_row["median_change_m_s"] == 0.0 and field_row["p10_change_m_s"] == 0.0
    gait = load_gait("fast")
    cycles = max(1, round(0.7 / float(gait.period_s)))
    direct = robustness(gait, 2, RobotParams(mass_kg=1.7), _module().ranges_for("servo zero"),
                        0, num_cycles=cycles, sensitivity_steps=0, num_workers=1)  # fmt: skip
    assert zero_row["survived"] == direct["survived"]
    assert zero_row["speed_median_m_s"] == direct["speed_m_s"]["median"]
    assert zero_row["speed_p10_m_s"] == direct["speed_m_s"]["p10"]
    assert math.isclose(
        zero_row["p10_change_m_s"], zero_row["speed_p10_m_s"] - field_row["speed_p10_m_s"]
    )


def test_an_unknown_row_is_one_line_exit_2():
    proc = _run("--only", "gremlins", "fast")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "--only" in proc.stderr
