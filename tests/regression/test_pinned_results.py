"""Pinned results: redesigns must not change a number.

The files in data/ are re-made and compared: exports byte for byte; results (JSON) up to
the last bits of another CPU (``tests/same_numbers.py``: a relative 1e-9, exact for every
integer, string and flag; evaluation is deterministic on one machine, and numpy's
reductions round by the CPU's SIMD extensions):

- ``sim_058.json`` / ``sim_170.json``: ``simulate --json`` of the original gait at 0.58
  and 1.7 kg made by evogait at commit 34c1861, before issues 9-11. They now pin the
  formula servo (``FORMULA_SERVO``): the three-actuator servo of issue 11 with the old
  law's parameters reproduces them exactly. One number was changed on purpose in issue
  10: ``cycle_continuity_rad`` (computed one way, on the 40-column genome grid;
  0.22982567841358228 -> 0.21265239847455092).
- ``*_servo.json``, the curriculum hand-over and the quick default: re-made when issue 11
  replaced the servo model by the measured one (quick default best +0.6387 -> +0.6807);
  the CM-530 and .mtn exports of the original are unchanged since 34c1861.
- ``curriculum_*`` and ``quick_*``: re-made in issue 20, when ``search.keep_start`` (on
  for new configs and the quick default) began to score each stage's start gait once at
  its generation 0 and keep it as the stage's best until beaten: generation 0 logs one
  more evaluation and 'start_fitness', every row 'best_is_start', and a best the start
  still leads is the start gait. The quick default is pinned on 2 of its 20 generations
  (its config otherwise as built in; the 20-generation pin cost 471 s on a slow machine):
  the start, the original at +0.5859, leads both, so quick_best.json is the original.
  They were re-made on a 2-core AMD EPYC (numpy SIMD X86_V3, no AVX-512), where the
  curriculum pin of before already differed in the last digits (e.g. stage 2's best
  +0.1443329236188443 -> ...885966): floating point of another CPU, not a redesign.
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
from same_numbers import assert_same_numbers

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


def final_state(run: Path) -> dict:
    """The newest checkpoint's population (its SHA-256), fitness and start record."""
    import hashlib

    import numpy as np

    from evogait.evolve.checkpoint import find_latest, load_checkpoint

    state = load_checkpoint(find_latest(run))
    population = np.ascontiguousarray(state["population"], dtype="<f8")
    return {
        "population_sha256": hashlib.sha256(population.tobytes()).hexdigest(),
        "fitness": state["fitness"].tolist(),
        "start": state.get("start"),
    }


@pytest.mark.parametrize("mass, pinned", [(0.58, "sim_058.json"), (1.7, "sim_170.json")])
def test_the_formula_servo_reproduces_the_simulation_before_the_measured_servo(mass, pinned):
    """The 3-actuator servo (issue 11) with the old law's parameters is the old servo."""
    params = RobotParams(mass_kg=mass, servo=FORMULA_SERVO)
    with Simulator() as sim:
        (scored,) = simulate_and_score(sim, [original_gait()], Scenario(robot=params))
    pin = json.loads((DATA / pinned).read_text())
    made = {k: v for k, v in scored.metrics.items() if k not in ("fitness", "sim_steps")}
    assert_same_numbers(made, {k: v for k, v in pin.items() if k not in ("gait", "period_s")})


@pytest.mark.parametrize(
    "mass, pinned", [("0.58", "sim_058_servo.json"), ("1.7", "sim_170_servo.json")]
)
def test_simulate_json_of_the_original(tmp_path, mass, pinned):
    r = evogait("simulate", "--mass", mass, "--json", cwd=tmp_path)
    assert_same_numbers(json.loads(r.stdout), json.loads((DATA / pinned).read_text()))


def test_mtn_export_of_the_original(tmp_path):
    evogait("export", "original", "--format", "mtn", "--out", "o.mtn", cwd=tmp_path)
    assert (tmp_path / "o.mtn").read_bytes() == (DATA / "original.mtn").read_bytes()


PINNED_CAP = 300
"""The default speed cap when the CM-530 program was pinned; the program writes the cap
in two places, which are all that may differ with today's default."""


def test_cm530_export_of_the_original(tmp_path):
    from evogait.transfer.calibration import DEFAULT_SPEED_CAP

    evogait("export", "original", "--format", "cm530-c", "--out", "fw", cwd=tmp_path)
    made = sorted(p.name for p in (tmp_path / "fw").iterdir())
    assert made == sorted(p.name for p in (DATA / "cm530").iterdir())
    cap_lines = {  # pinned text -> today's (nothing else may change)
        "README.md": [
            (f"{PINNED_CAP} in the gait (cap {PINNED_CAP})",
             f"{DEFAULT_SPEED_CAP} in the gait (cap {DEFAULT_SPEED_CAP})"),
        ],
        "gait_table.h": [
            (f"#define GAIT_SPEED {PINNED_CAP}\n", f"#define GAIT_SPEED {DEFAULT_SPEED_CAP}\n"),
            (f"#define GAIT_SPEED_CAP {PINNED_CAP}\n",
             f"#define GAIT_SPEED_CAP {DEFAULT_SPEED_CAP}\n"),
        ],
    }  # fmt: skip
    for name in made:
        pinned = (DATA / "cm530" / name).read_bytes()
        for old, new in cap_lines.get(name, []):
            assert pinned.count(old.encode()) == 1, (name, old)
            pinned = pinned.replace(old.encode(), new.encode())
        assert (tmp_path / "fw" / name).read_bytes() == pinned, name


def test_curriculum_hand_over(tmp_path):
    evogait("evolve", str(DATA / "curriculum.json"), "--out", "run", cwd=tmp_path)
    run = tmp_path / "run"
    for k in (1, 2):
        made = json.loads((run / f"best_stage{k}.json").read_text())
        assert_same_numbers(made, json.loads((DATA / f"curriculum_best_stage{k}.json").read_text()))
    assert_same_numbers(rows(run), json.loads((DATA / "curriculum_rows.json").read_text()))


QUICK_PIN_GENERATIONS = 2
"""Generations of the quick default's pin: its whole code path in about a minute."""


def test_quick_default(tmp_path):
    """The README's main job (``evogait evolve``, the built-in config) on 2 generations."""
    from evogait.evolve.config import QUICK, with_overrides

    evogait("evolve", "--generations", str(QUICK_PIN_GENERATIONS), "--out", "run", cwd=tmp_path)
    run = tmp_path / "run"
    # Every section as the default has it; only the generations are fewer.
    made = json.loads((run / "config.json").read_text())
    short = with_overrides(QUICK, {"generations": QUICK_PIN_GENERATIONS})
    assert made == short.model_dump(mode="json")
    best = json.loads((run / "best.json").read_text())
    assert_same_numbers(best, json.loads((DATA / "quick_best.json").read_text()))
    pinned = json.loads((DATA / "quick_rows.json").read_text())
    assert_same_numbers(rows(run), pinned)
    # The original gait's score, which no member of these generations reaches.
    assert pinned[0]["start_fitness"] == 0.5859111376159034
    assert [r["best_fitness"] for r in pinned] == [0.5859111376159034] * 2
    assert [r["best_is_start"] for r in pinned] == [True, True]
    # The GA's last generation itself, bit for bit (best.json is the start gait).
    assert_same_numbers(final_state(run), json.loads((DATA / "quick_state.json").read_text()))


def test_the_quick_default_is_what_the_readme_says():
    """Population 24, 20 generations, 0.58 kg, ABS unweighted, the start gait kept."""
    from evogait.evolve.config import QUICK

    readme = (Path(__file__).parents[2] / "README.md").read_text()
    assert "the built-in quick default (population 24, 20 generations, 0.58 kg" in readme
    assert QUICK.search.population_size == 24 and QUICK.search.keep_start
    assert [(st.mass_kg, st.generations) for st in QUICK.stages] == [(0.58, 20)]
    assert QUICK.search.init.gait == "original" and QUICK.fitness.abs == 0.0
