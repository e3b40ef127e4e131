"""The built-in `robust` gait: it loads, says how it was made, and every path takes it."""

from __future__ import annotations

import json
import sys
import tomllib
from importlib import resources
from pathlib import Path

import pytest
from click.testing import CliRunner

from evogait.cli import cli
from evogait.evolve.config import migrate_config, parse_config
from evogait.gait import MatrixGait, load_gait
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import check_plan, make_plan

ROOT = Path(__file__).resolve().parents[2]


def _document() -> dict:
    ref = resources.files("evogait.gait").joinpath("data/robust.json")
    return json.loads(ref.read_text())


def test_it_loads_as_a_type_a_matrix_gait():
    gait = load_gait("robust")
    assert isinstance(gait, MatrixGait) and gait.robot == "bioloid-a"
    assert gait.period_s == load_gait("original").period_s


def test_its_file_records_the_config_seed_and_version_it_was_made_with():
    made = _document()["meta"]["made_by"]
    assert made["command"].startswith("evogait evolve experiments/robust_curriculum.toml")
    assert made["evogait"] and made["seed"] == 0
    # Read as a run directory's config.json is (fields added since then get the value
    # that run used, e.g. search.keep_start false).
    recorded = parse_config(migrate_config(made["config"]))
    shipped = tomllib.loads((ROOT / "experiments/robust_curriculum.toml").read_text())
    expected = parse_config(shipped)
    # The experiment file is the config the gait was made with (evaluation aside).
    for section in ("search", "fitness", "simulation", "robust", "randomise", "stages"):
        assert getattr(recorded, section) == getattr(expected, section), section
    assert recorded.robust.trials == 5 and recorded.simulation.servo == "measured"


def test_it_walks_on_the_nominal_heavy_robot():
    with Simulator() as sim:
        (s,) = simulate_and_score(sim, [load_gait("robust")], Scenario.for_robot(1.7))
    assert not s.metrics["fell"] and s.metrics["dx_m"] > 0.4


def test_every_hardware_path_takes_it(tmp_path):
    check_plan(make_plan(load_gait("robust"), Calibration()))
    runner = CliRunner()
    for fmt, out in (("mtn", "r.mtn"), ("cm530-c", "fw")):
        res = runner.invoke(
            cli, ["export", "robust", "--format", fmt, "--out", str(tmp_path / out)]
        )
        assert res.exit_code == 0, res.output
    assert (tmp_path / "r.mtn").stat().st_size > 0 and (tmp_path / "fw").is_dir()


@pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
def test_play_sends_it_within_the_limits(tmp_path):
    """One cycle in real time (about 12 s plus the ramp) on an emulated bus."""
    sys.path.insert(0, str(ROOT / "tests/hardware"))
    from ax12_emulator import AX12Bus

    present = {i: 512 for i in range(1, 19)}
    with AX12Bus(tmp_path, positions=present) as emu:
        res = CliRunner().invoke(
            cli, ["play", "robust", "--port", str(emu.path), "--latency-ms", "100"]
        )
        syncs = emu.syncs()
    assert res.exit_code == 0, res.output
    cal = Calibration()
    assert syncs
    for sync in syncs:
        for servo_id, (goal, _speed) in sync.items():
            low, high = cal.limits_of(servo_id)
            assert low <= goal <= high
