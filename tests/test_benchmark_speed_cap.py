"""benchmarks/speed_cap.py: a gait played faster, the joint speed it needs, against the cap.

A tiny run: the period scales by each factor, the peak joint speed by its inverse (the
same table), the units follow from 0.111 rpm a unit, the cap column from the default speed
cap (``DEFAULT_SPEED_CAP``), and the rollout is the simulator's own (a faster `fast` goes
further in the same time).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

from evogait.gait import load_gait
from evogait.transfer.calibration import DEFAULT_SPEED_CAP

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/speed_cap.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(SCRIPT), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_periods_peaks_units_and_cap():
    proc = _run("--factors", "1,0.5", "--duration", "0.7", "--workers", "1", "--json")
    assert proc.returncode == 0, proc.stderr
    one, half = json.loads(proc.stdout)
    period = float(load_gait("fast").period_s)
    assert one["period_s"] == period and math.isclose(half["period_s"], period / 2)
    assert math.isclose(half["peak_rad_s"], 2 * one["peak_rad_s"], rel_tol=1e-12)
    unit = 0.111 * 2 * math.pi / 60
    for r in (one, half):
        assert math.isclose(r["peak_units"], r["peak_rad_s"] / unit, rel_tol=1e-12)
        assert r["within_cap"] == (r["peak_units"] <= DEFAULT_SPEED_CAP)
    assert one["within_cap"] and not half["within_cap"]  # fast: 260 units; twice: 520
    assert "survived" not in one  # no --trials: the nominal robot only


def test_bad_factor_is_one_line_exit_2():
    proc = _run("--factors", "1,0")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "--factors" in proc.stderr
