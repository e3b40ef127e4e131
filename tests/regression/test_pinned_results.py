"""Pinned results: redesigns must not change a number.

The files in data/ are re-made and compared exactly (bytes for files, equality for JSON
numbers; no tolerance: evaluation is deterministic):

- ``sim_058.json`` / ``sim_170.json``: ``simulate --json`` of the original gait at 0.58
  and 1.7 kg made by evogait at commit 34c1861, before issues 9-11. They now pin the
  formula servo (``FORMULA_SERVO``): the three-actuator servo of issue 11 with the old
  law's parameters reproduces them exactly. One number was changed on purpose in issue
  10: ``cycle_continuity_rad`` (computed one way, on the 40-column genome grid;
  0.22982567841358228 -> 0.21265239847455092).
- ``*_servo.json``, the curriculum hand-over and the quick default: re-made when issue 11
  replaced the servo model by the measured one (quick default best +0.6387 -> +0.6807);
  the CM-530 and .mtn exports of the original are unchanged since 34c1861.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from evogait.evolve.rundir import TIMING_KEYS
from evogait.gait import original_gait
from evogait.robot.params import FORMULA_SERVO, RobotParams
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario

DATA = Path(__file__).parent / "data"


def evogait(*args: str, cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    r = subprocess.run(
        [sys.executable, "-m", "evogait.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert r.returncode == 0, r.stderr
    return r


def rows(run: Path) -> list[dict]:
    out = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines() if x]
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in out]


@pytest.mark.parametrize("mass, pinned", [(0.58, "sim_058.json"), (1.7, "sim_170.json")])
def test_the_formula_servo_reproduces_the_simulation_before_the_measured_servo(mass, pinned):
    """The 3-actuator servo (issue 11) with the old law's parameters is the old servo."""
    params = RobotParams(mass_kg=mass, servo=FORMULA_SERVO)
    with Simulator() as sim:
        (scored,) = simulate_and_score(sim, [original_gait()], Scenario(robot=params))
    pin = json.loads((DATA / pinned).read_text())
    made = {k: v for k, v in scored.metrics.items() if k not in ("fitness", "sim_steps")}
    assert made == {k: v for k, v in pin.items() if k not in ("gait", "period_s")}


@pytest.mark.parametrize(
    "mass, pinned", [("0.58", "sim_058_servo.json"), ("1.7", "sim_170_servo.json")]
)
def test_simulate_json_of_the_original(tmp_path, mass, pinned):
    r = evogait("simulate", "--mass", mass, "--json", cwd=tmp_path)
    assert json.loads(r.stdout) == json.loads((DATA / pinned).read_text())


def test_mtn_export_of_the_original(tmp_path):
    evogait("export", "original", "--format", "mtn", "--out", "o.mtn", cwd=tmp_path)
    assert (tmp_path / "o.mtn").read_bytes() == (DATA / "original.mtn").read_bytes()


def test_cm530_export_of_the_original(tmp_path):
    evogait("export", "original", "--format", "cm530-c", "--out", "fw", cwd=tmp_path)
    made = sorted(p.name for p in (tmp_path / "fw").iterdir())
    assert made == sorted(p.name for p in (DATA / "cm530").iterdir())
    for name in made:
        assert (tmp_path / "fw" / name).read_bytes() == (DATA / "cm530" / name).read_bytes(), name


def test_curriculum_hand_over(tmp_path):
    evogait("evolve", str(DATA / "curriculum.json"), "--out", "run", cwd=tmp_path)
    run = tmp_path / "run"
    for k in (1, 2):
        made = (run / f"best_stage{k}.json").read_bytes()
        assert made == (DATA / f"curriculum_best_stage{k}.json").read_bytes(), k
    assert rows(run) == json.loads((DATA / "curriculum_rows.json").read_text())


@pytest.mark.slow
def test_quick_default(tmp_path):
    """The README's main job (about 2.5 min on 2 cores)."""
    evogait("evolve", "--out", "run", cwd=tmp_path)
    run = tmp_path / "run"
    assert (run / "best.json").read_bytes() == (DATA / "quick_best.json").read_bytes()
    pinned = json.loads((DATA / "quick_rows.json").read_text())
    assert rows(run) == pinned
    assert pinned[-1]["best_fitness"] == 0.6807127285816283
