"""The steering built-ins (issue 21): each loads, says how it was made, replays to the
numbers its file records, and every hardware path takes it."""

from __future__ import annotations

import json
from importlib import resources

import pytest
from click.testing import CliRunner

from evogait.cli import cli
from evogait.evolve.config import migrate_config, parse_config
from evogait.gait import BUILTIN_GAITS, STEERING_GAITS, GaitFileError, load_gait, steering_gait
from evogait.robot.params import RobotParams
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import check_plan, make_plan


def _document(name: str) -> dict:
    ref = resources.files("evogait.gait").joinpath(f"data/{name}.json")
    return json.loads(ref.read_text())


def test_they_are_built_ins():
    assert set(STEERING_GAITS) <= set(BUILTIN_GAITS)
    for name in STEERING_GAITS:
        gait = load_gait(name)
        assert gait.robot == "bioloid-a" and 0.4 <= gait.period_s <= 2.0
    with pytest.raises(GaitFileError, match="not a steering gait"):
        steering_gait("moonwalk")


@pytest.mark.parametrize("name", STEERING_GAITS)
def test_its_file_says_how_it_was_made(name):
    meta = _document(name)["meta"]
    made = meta["made_by"]
    searches = [c.split()[2] for c in made["commands"] if c.startswith("evogait evolve ")]
    assert searches and all(s.startswith("experiments/") for s in searches)
    config = parse_config(migrate_config(made["config"]))
    assert config.stages[-1].mass_kg == 1.7
    assert config.name == searches[-1].removeprefix("experiments/").removesuffix(".toml")
    selection = meta["selection"]
    assert selection["validation"]["trials"] >= 20  # random robots, another seed's or seed 0's


@pytest.mark.parametrize("name", STEERING_GAITS)
def test_it_replays_to_the_nominal_numbers_its_file_records(name):
    """30 s on the nominal 1.7 kg robot, as the selection played it: the same numbers."""
    recorded = _document(name)["meta"]["selection"]["nominal_30s"]
    robot = RobotParams(mass_kg=1.7)
    with Simulator(1) as sim:
        (scored,) = simulate_and_score(
            sim, [load_gait(name)], Scenario(robot=robot, duration_s=30.0)
        )
    m = scored.metrics
    assert m["dx_m"] == pytest.approx(recorded["dx_m"], rel=1e-9, abs=1e-12)
    assert m["dy_m"] == pytest.approx(recorded["dy_m"], rel=1e-9, abs=1e-12)
    assert m["heading_change_deg"] == pytest.approx(
        recorded["heading_change_deg"], rel=1e-9, abs=1e-9
    )
    assert (not m["fell"]) == recorded["survived"]


@pytest.mark.parametrize("name", STEERING_GAITS)
def test_every_hardware_path_takes_it(tmp_path, name):
    check_plan(make_plan(load_gait(name), Calibration()))
    res = CliRunner().invoke(
        cli, ["export", name, "--format", "mtn", "--out", str(tmp_path / f"{name}.mtn")]
    )
    assert res.exit_code == 0, res.output
