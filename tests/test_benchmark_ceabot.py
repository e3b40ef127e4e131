"""benchmarks/ceabot.py: the CEABOT fixture and a tiny run of the benchmark.

The fixture (tests/data/ceabot/) must be the cut recorded in its README (SHA-256) and
import to the fast walk's loop as read from the team's file by hand: 6 keyframes of
0.072 s / 2.0, ID 1 swinging 135-235-285-335-235-185. The tiny run plays the open-loop
fall (under a second, as issue 23 says) and the ankle-pitch gains that walk 10 strides.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
from pathlib import Path

import numpy as np

from evogait.motionfile.read import read_motion
from evogait.motionfile.to_gait import motion_keyframes

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/ceabot.py"
_spec = importlib.util.spec_from_file_location("ceabot", SCRIPT)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

FIXTURE_SHA256 = "8ac9a9cb1c7f4432a1a9719a7cc4b7c3aa08fb04e9b1398fad6b9847bb4010c9"
STEP_S = 0.072 / 2.0  # play time / speed rate of every step of pages 5-6


def test_fixture_is_the_recorded_cut_of_pages_5_6():
    assert hashlib.sha256(bench.FIXTURE.read_bytes()).hexdigest() == FIXTURE_SHA256
    motion = read_motion(bench.FIXTURE)
    assert len(motion.pages) == 6
    assert [p.name for p in motion.pages[4:6]] == ["fst_F_R_L_M", "fst_F_L_R_M"]
    poses, move_s, pause_s = motion_keyframes(motion, 5, 6)
    assert np.allclose(move_s, STEP_S) and not pause_s.any()
    # ID 1 (right shoulder pitch) over the 6 steps, from the page text.
    assert poses[:, 1].tolist() == [135, 235, 285, 335, 235, 185]


def test_import_gives_the_loop():
    gait = bench.load_fast()
    assert math.isclose(gait.period_s, 6 * STEP_S)
    assert tuple(gait.motor_ids) == (1, 2, *range(7, 19))


def test_tiny_run_falls_open_loop_and_walks_with_ankle_pitch(capsys):
    assert bench.main(["--tiny", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["gains"] for r in rows] == list(bench.TINY)
    open_loop, ankle = rows
    assert open_loop["knee_ankle_hip_roll"] is None and not open_loop["stood_10"]
    assert 0 < open_loop["time_to_fall_10_s"] < 1.0  # issue 23: "in under a second"
    assert ankle["knee_ankle_hip_roll"] == [0.0, 0.5, 0.0, 0.0]
    assert ankle["stood_10"] and ankle["time_to_fall_10_s"] is None
    # Stood: speed is dx over the 10 cycles played.
    assert math.isclose(ankle["speed10_m_s"], ankle["dx10_m"] / (10 * 6 * STEP_S), rel_tol=0.02)
    assert ankle["dx10_m"] > 0.4
    # Deterministic: the same rollouts again give the same numbers.
    assert bench.main(["--tiny", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == rows


def test_bad_mass_is_one_line_exit_2(capsys):
    assert bench.main(["--tiny", "--mass", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ceabot.py: error: --mass") and err.count("\n") == 1
