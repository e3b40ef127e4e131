"""benchmarks/drive_goal.py: a tiny run (2 variants, 10 s drives) whose JSON numbers follow
from its own per-trial values, the same trials for both sets, and bad flags refused."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from evogait.robust.stats import quantiles, wilson_interval

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/drive_goal.py"
_spec = importlib.util.spec_from_file_location("drive_goal", SCRIPT)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


@pytest.fixture(scope="module")
def tiny():
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--trials", "2", "--max-time", "10", "--json"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    return json.loads(proc.stdout)


def test_tiny_run_follows_from_its_trials(tiny):
    s = tiny["settings"]
    assert (s["trials"], s["max_time_s"], s["mass_kg"], s["seed"]) == (2, 10.0, 1.7, 0)
    assert set(tiny["bars"]) == set(bench.BARS)
    for bar, per_set in tiny["bars"].items():
        assert list(per_set) == ["builtin", "stock"]
        for r in per_set.values():
            trials, summary = r["per_trial"], r["summary"]
            assert len(trials) == summary["trials"] == 2
            k = sum(t["reached"] for t in trials)
            assert summary["reached"] == k and summary["reached_fraction"] == k / 2
            assert summary["reached_wilson_lo"] == wilson_interval(k, 2)[0]
            assert summary["falls"] == sum(t["fell"] for t in trials)
            for key, field in (
                ("median_final_error_m", "final_error_m"),
                ("median_lateral_error_m", "lateral_error_m"),
                ("median_time_to_reach_s", "time_to_reach_s"),
            ):
                assert summary[key] == quantiles([t[field] for t in trials])["median"]
            assert r["passed"] == (summary["reached_fraction"] >= bench.REACHED_BAR)
            gy = bench.BARS[bar]["goal"][1]
            for t in trials:
                assert t["lateral_error_m"] == pytest.approx(abs(gy - t["final_y_m"]))
                assert t["time_s"] <= 10.0 + 0.2 and "path" not in t
                assert t["reached"] == (
                    t["stopped"] and t["final_error_m"] <= bench.BARS[bar]["tolerance_m"]
                )
    # 10 s is too short for these goals: none reached, none fell on these two robots
    assert all(
        r["summary"]["reached"] == 0 for per_set in tiny["bars"].values() for r in per_set.values()
    )


def test_the_table_has_a_row_per_bar_and_set(tiny):
    lines = bench.table(tiny["bars"]).splitlines()
    assert len(lines) == 2 + 4 and all(len(line) <= 100 for line in lines)
    assert lines[2].split()[:4] == ["a", "(1.5,", "1)", "m"] and lines[2].endswith("FAIL")


@pytest.mark.parametrize(
    "args", [["--trials", "0"], ["--max-time", "nan"], ["--mass", "-1"], ["--mtn", "nope.mtn"]]
)
def test_bad_flags_are_one_line(args):
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, cwd=ROOT
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "drive_goal.py: error" in lines[0]


def test_ranges_are_named_sets_or_files_as_in_the_commands():
    from evogait.robust.config import resolve_ranges

    run = [sys.executable, str(SCRIPT), "--trials", "1", "--max-time", "1", "--json"]
    proc = subprocess.run([*run, "--ranges", "field"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    settings = json.loads(proc.stdout)["settings"]
    assert settings["ranges"] == resolve_ranges("field").model_dump(mode="json")
    bad = subprocess.run([*run, "--ranges", "fild"], capture_output=True, text=True, cwd=ROOT)
    lines = bad.stderr.strip().splitlines()
    assert bad.returncode == 2 and len(lines) == 1, bad.stderr
    assert lines[0] == (
        "drive_goal.py: error: 'fild': no such ranges file, nor named ranges (default, field)"
    )
