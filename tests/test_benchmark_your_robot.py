"""benchmarks/your_robot.py on a tiny budget: every stage runs, the rows are the true
robot's, a rerun reuses every stage, the truth is the field draw it names."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from evogait.robust.config import resolve_ranges
from evogait.robust.sampler import draws

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/your_robot.py"
TINY = [
    "--robots", "3", "--generations", "1", "--trials", "3", "--true-trials", "1",
    "--duration", "2", "--identify-evals", "4", "--servos", "13,14",
    "--adapt-args", "--population 4 --trials 1 --duration 2 --candidate-trials 1",
]  # fmt: skip


def _module():
    spec = importlib.util.spec_from_file_location("your_robot", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_true_robot_is_the_field_draw_with_the_trial_parameters_nominal():
    m = _module()
    truth = m.true_robot(3)
    values = draws((3, 0, 0), 1, resolve_ranges("field"))[0]
    assert truth.mass_kg == pytest.approx(1.7 * values["mass_scale"])
    assert truth.servo.latency_of(13) == pytest.approx(
        values["latency_s"] + dict(values["servo_latency_s"])[13]
    )
    assert truth.floor_friction == 0.8 and truth.floor_tilt_rad == (0.0, 0.0)
    assert truth.servo.supply_voltage_v == 11.1 and not truth.disturbance.active


def test_tiny_run_prints_every_table_and_reuses_its_stages(tmp_path):
    out = tmp_path / "yr"
    cmd = [sys.executable, str(SCRIPT), "--out", str(out), *TINY, "--plot", str(tmp_path / "s.png")]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert first.returncode == 0, first.stderr[-2000:]
    for text in ("robot 3", "fast adapted+comp", "stock compensated", "bar:", "dead time <= 3 ms",
                 "trials step"):  # fmt: skip
        assert text in first.stdout, text
    summary = json.loads((out / "summary.json").read_text())
    (res,) = summary
    names = ["stock", "stock compensated", "fast", "fast compensated", "fast adapted+comp"]
    # The trials' choice is the last row when the choice stood on some trial.
    chosen = res["trials_step"]["chosen"]
    assert [x["gait"] for x in res["rows"]] == names + (
        ["trials' choice"] if chosen is not None else []
    )
    assert all(x["trials"] == 3 for x in res["rows"])
    assert len(res["accuracy"]) >= 3 and 0 <= res["accuracy"]["dead_time"] <= 1
    assert (tmp_path / "s.png").stat().st_size > 10_000
    # A rerun does nothing again: every stage's result is there (the same numbers).
    again = subprocess.run(cmd[:-2], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert again.returncode == 0
    assert json.loads((out / "summary.json").read_text()) == summary
    assert "adapt:" not in again.stderr
