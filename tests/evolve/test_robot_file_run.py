"""A run with an identified robot (``--robot FILE.toml``): config.json holds the
parameters, and resume and the report's re-simulation use them without the file."""

from __future__ import annotations

import json

import pytest
from tiny_run import TINY, assert_same_run, final

from evogait.evolve.config import QUICK, parse_config, with_overrides
from evogait.evolve.rundir import load_run_config
from evogait.evolve.runner import create_run, run_evolution
from evogait.robot.file import parse_robot_file
from evogait.viz.rundata import load_run, simulate_entries

ROBOT = {"robot": "bioloid-a", "servo": {"latency_s": 0.05, "stiffness_scale": 0.6}}


def _tiny(model=None):
    cfg = parse_config({**TINY, "stages": [{"mass_kg": 0.58, "generations": 2}]})
    if model is None:
        return cfg
    return with_overrides(cfg, {"simulation.model": model.model_dump(mode="json")})


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("identified")
    model = parse_robot_file(ROBOT).model
    ident = create_run(_tiny(model), root / "ident")
    run_evolution(ident)
    plain = create_run(_tiny(), root / "plain")
    run_evolution(plain)
    return ident, plain


def test_config_json_holds_the_identified_parameters(runs):
    ident, _ = runs
    sim = json.loads((ident / "config.json").read_text())["simulation"]
    assert sim["model"] == {"servo": ROBOT["servo"], "body": {}}
    assert load_run_config(ident).simulation.model.servo == ROBOT["servo"]


def test_the_report_resimulates_the_logged_best_on_the_identified_robot(runs):
    ident, plain = runs
    data = load_run(ident)
    (result,) = simulate_entries(data.bests, data.config, num_threads=1)
    assert result.robot.servo.latency_s == 0.05 and result.robot.servo.stiffness_scale == 0.6
    assert result.metrics["fitness"] == result.entry.logged["fitness"]
    assert final(ident)[1] != final(plain)[1]  # the robot changed the run
    # The same gait on the plain robot scores otherwise.
    (other,) = simulate_entries(data.bests, _tiny(), num_threads=1)
    assert other.metrics["fitness"] != result.metrics["fitness"]


def test_a_resumed_identified_run_ends_as_the_uninterrupted_one(runs, tmp_path):
    ident, _ = runs
    run = create_run(load_run_config(ident), tmp_path / "again")

    def stop(row):
        if row["generation"] == 0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop)
    run_evolution(run)
    assert_same_run(ident, run)


def test_evolve_robot_file_fills_robot_and_model():
    model = parse_robot_file(ROBOT).model
    cfg = with_overrides(QUICK, {"robot": "bioloid-a-long", "simulation.model": model.model_dump()})
    assert cfg.simulation.robot == "bioloid-a-long" and cfg.simulation.model == model
