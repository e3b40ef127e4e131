"""The built-in `fast` gait: it records how it was made (two searches, a pick and a
selection), walks at least 15 cm/s straight over 30 s at 1.7 kg with its feet kept down
(the walk check), and plays on the robot within the default speed cap."""

from __future__ import annotations

import json
import tomllib
from importlib import resources
from pathlib import Path

import pytest
from click.testing import CliRunner

from evogait.cli import cli
from evogait.evolve.config import migrate_config, parse_config
from evogait.fitness import FitnessConfig
from evogait.gait import MatrixGait, load_gait
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import check_plan, make_plan, speed_shortfall
from evogait.walkcheck import check_of

ROOT = Path(__file__).resolve().parents[2]


def _made_by() -> dict:
    ref = resources.files("evogait.gait").joinpath("data/fast.json")
    return json.loads(ref.read_text())["meta"]["made_by"]


def test_its_file_records_both_runs_configs_seeds_optimiser_and_version():
    made = _made_by()
    assert made["optimiser"].startswith("cmaes") and made["evogait"]
    assert [c.split()[2] for c in made["commands"][::2]] == [
        "experiments/fast_walk_check.toml",
        "experiments/fast_walk_check2.toml",
    ]
    assert made["commands"][1].startswith("python experiments/pick_member.py runs/fast_walk_check")
    assert made["commands"][3].startswith(
        "python experiments/select_fast_walk.py runs/fast_walk_check2"
    )
    selection = made["steps"][2]["selection"]
    assert selection["run"] == "fast_walk_check2" and selection["validation"]["trials"] == 30
    for step, name in zip(made["steps"][:2], ("fast_walk_check", "fast_walk_check2"), strict=True):
        recorded = parse_config(migrate_config(step["config"]))  # as config.json is read
        shipped = parse_config(tomllib.loads((ROOT / f"experiments/{name}.toml").read_text()))
        for section in ("search", "fitness", "simulation", "robust", "randomise", "stages"):
            got, want = getattr(recorded, section), getattr(shipped, section)
            if section == "search":  # step 2 starts from step 1's member, a local file
                got, want = (
                    got.model_copy(update={"init": None}),
                    want.model_copy(update={"init": None}),
                )
            assert got == want, (name, section)
        assert step["seed"] == shipped.seed
    assert made["config"] == made["steps"][1]["config"] and made["seed"] == made["steps"][1]["seed"]


@pytest.fixture(scope="module")
def walked():
    gait = load_gait("fast")
    scenario = Scenario.for_robot(1.7, duration_s=30.0)
    with Simulator() as sim:
        (s,) = simulate_and_score(sim, [gait], scenario, FitnessConfig(distance="speed"))
    return gait, s


def test_it_walks_15_cm_s_straight_for_30_s_on_the_nominal_heavy_robot(walked):
    gait, s = walked
    m = s.metrics
    assert isinstance(gait, MatrixGait) and gait.robot == "bioloid-a"
    assert not m["fell"] and m["sim_time_s"] == pytest.approx(30.0)
    assert m["speed_m_s"] >= 0.15
    assert abs(m["heading_change_deg"]) < 15.0
    assert abs(m["dy_m"]) < 0.1 * m["dx_m"]


def test_it_keeps_a_foot_down(walked):
    _, s = walked
    check = check_of(s.traj, s.z_fall_m)
    assert check["passes"], check
    assert check["airborne_share"] <= 0.02


def test_every_hardware_path_takes_it_within_the_default_speed_cap(tmp_path):
    plan = make_plan(load_gait("fast"), Calibration())
    check_plan(plan)
    assert speed_shortfall(plan) is None  # evolved within the speed cap it ran with, 400
    runner = CliRunner()
    for fmt, out in (("mtn", "f.mtn"), ("cm530-c", "fw")):
        res = runner.invoke(cli, ["export", "fast", "--format", fmt, "--out", str(tmp_path / out)])
        assert res.exit_code == 0, res.output
        assert "lag" not in res.output
