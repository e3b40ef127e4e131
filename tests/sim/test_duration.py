"""Fixed simulated times and cycle counts: one bound everywhere, and the time reported is
the time played (issue 20: ``duration_s = 1e-9`` played nothing and scored 0, and
``simulate --duration 0.001`` said ``play_s 58.91``, the cycles' time)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from evogait.cli import main
from evogait.evolve.config import ConfigError, parse_config
from evogait.fitness import FitnessConfig
from evogait.gait import load_gait
from evogait.metrics import play_time
from evogait.robot.params import RobotParams
from evogait.score import simulate_and_score
from evogait.sim.config import MIN_DURATION_S, RECORD_DT, check_duration_s
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.sim.trajectory import Trajectory

BOUND = "must be 0.024..3600 s (at least one 24 ms control period of the servos)"
TOO_SHORT_OR_LONG = [1e-9, 0.001, 0.0025, 0.0239, 0.0, -1.0, 3600.001, 1e308]


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_bound_is_one_control_period_of_the_servos():
    assert MIN_DURATION_S == RobotParams().servo.control_period_s == 0.024
    assert check_duration_s(0.024) == 0.024 and check_duration_s(3600) == 3600.0
    for bad in [*TOO_SHORT_OR_LONG, math.nan, math.inf]:
        with pytest.raises(ValueError, match=r"^must be 0\.024\.\.3600 s"):
            check_duration_s(bad)
    with pytest.raises(ValueError, match="duration_s must be 0.024..3600 s"):
        Scenario(duration_s=math.nan)


@pytest.mark.parametrize("duration_s", TOO_SHORT_OR_LONG)
def test_every_way_in_refuses_the_same_durations(duration_s):
    with pytest.raises(ValueError, match=f"duration_s {BOUND[:20]}"):
        Scenario(duration_s=duration_s)
    with pytest.raises(ConfigError) as err:
        parse_config({"simulation": {"duration_s": duration_s}}, "run.toml")
    assert str(err.value).startswith(f"run.toml: simulation.duration_s: {BOUND}")


@pytest.mark.parametrize("flag", ["0.001", "1e-9", "0.0239", "0", "-1", "3601"])
def test_simulate_refuses_a_duration_in_one_line(capsys, flag):
    code, out, err = _cli(capsys, "simulate", "--duration", flag, "--json")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"evogait: error: command line: --duration: {BOUND}, got ")


@pytest.mark.parametrize("text", ["duration_s = 1e-9", "duration_s = 0.001", "num_cycles = 0"])
def test_evolve_refuses_such_a_config_before_the_run_directory(tmp_path, capsys, text):
    config = tmp_path / "run.toml"
    small = "[search]\npopulation_size = 4\nnum_elites = 1\ntournament_size = 2\n"
    stage = "[[stages]]\nmass_kg = 0.58\ngenerations = 1\n"
    config.write_text(f"{small}[simulation]\n{text}\n{stage}")
    code, out, err = _cli(capsys, "evolve", str(config), "--out", str(tmp_path / "run"))
    assert code == 2 and err.count("\n") == 1 and "simulation." + text.split()[0] in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("sim_dt", [0.001, 0.0025, 0.01])
@pytest.mark.parametrize("duration_s", [0.024, 0.03, 0.05, 0.25])
def test_play_and_sim_time_are_what_was_played(sim_dt, duration_s):
    """play_s: the gait time played (whole physics steps); sim_time_s: the last recorded
    sample (every 20 ms), so within one recording step below it; neither is the cycles'."""
    gait = load_gait("original")
    robot = RobotParams(mass_kg=0.58, sim_dt=sim_dt)
    sc = Scenario(robot=robot, duration_s=duration_s)
    with Simulator(1) as sim:
        (s,) = simulate_and_score(sim, [gait], sc)
    m, traj = s.metrics, s.traj
    played = round(duration_s / sim_dt) * sim_dt
    assert m["play_s"] == pytest.approx(played, abs=1e-12)
    assert abs(m["play_s"] - duration_s) <= sim_dt / 2 + 1e-12
    assert m["sim_time_s"] == pytest.approx(math.floor(played / RECORD_DT + 1e-9) * RECORD_DT)
    assert 0 < m["sim_time_s"] <= m["play_s"] < m["sim_time_s"] + RECORD_DT
    assert traj.num_samples == round(m["sim_time_s"] / RECORD_DT) + 1 >= 2
    assert m["sim_steps"] == round(1.0 / sim_dt) + round(duration_s / sim_dt) + 1
    assert not m["fell"] and not m["unstable"] and m["speed_m_s"] is not None


def test_simulate_reports_the_duration_played_not_the_cycles(capsys):
    for duration, play, recorded in [("0.024", 0.025, 0.02), ("0.5", 0.5, 0.5)]:
        code, out, err = _cli(capsys, "simulate", "--duration", duration, "--json")
        assert code == 0, err
        r = json.loads(out)
        assert r["play_s"] == pytest.approx(play) and r["sim_time_s"] == pytest.approx(recorded)
        code, out, err = _cli(capsys, "simulate", "--duration", duration)
        assert f"{play:g} s of 11.78 s cycles ({recorded:g} s simulated)" in out.splitlines()[0]


def test_a_play_time_of_zero_is_not_the_cycles_time():
    empty = np.zeros((0, 3))
    traj = Trajectory(
        *[empty] * 11, period_s=11.782, num_cycles=5, mass_kg=0.58, extra={"play_s": 0.0}
    )
    assert play_time(traj) == 0.0
    assert play_time(replace(traj, extra={})) == pytest.approx(5 * 11.782)


def test_speed_fitness_divides_by_the_time_played():
    gait = load_gait("fast")
    sc = Scenario(robot=RobotParams(mass_kg=0.58), num_cycles=3)
    with Simulator(1) as sim:
        (s,) = simulate_and_score(sim, [gait], sc, FitnessConfig(distance="speed", abs=0.0))
    assert s.metrics["play_s"] == pytest.approx(round(3 * gait.period_s / 0.0025) * 0.0025)


@pytest.mark.parametrize(
    ("cycles", "message"),
    [
        (0, "simulation.num_cycles: Input should be greater than or equal to 1"),
        (1001, "simulation.num_cycles: Input should be less than or equal to 1000"),
        (10**400, "simulation.num_cycles: "),
        (1.5, "simulation.num_cycles: Input should be a valid integer"),
    ],
)
def test_num_cycles_is_bounded_in_one_line(cycles, message):
    with pytest.raises(ConfigError) as err:
        parse_config({"simulation": {"num_cycles": cycles}}, "run.toml")
    assert str(err.value).startswith(f"run.toml: {message}") and "\n" not in str(err.value)
    assert len(str(err.value)) < 300
    with pytest.raises(ValueError, match="num_cycles must be >= 1"):
        Scenario(num_cycles=0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--cycles", "0"], "--cycles: Input should be greater than or equal to 1"),
        (["--cycles", "1000"], "--cycles 1000 of 11.782 s is 11782 s of simulation; at most"),
        (["--cycles", "1001"], "--cycles"),
        (["--cycles", "9" * 500], "--cycles"),
    ],
)
def test_simulate_refuses_a_cycle_count_in_one_line(capsys, args, message):
    code, out, err = _cli(capsys, "simulate", *args, "--json")
    assert code == 2 and out == "" and err.count("\n") == 1 and message in err, err


def test_one_cycle_and_the_longest_duration_are_accepted():
    gait = load_gait("fast")
    sc = Scenario(robot=RobotParams(mass_kg=0.58), num_cycles=1)
    with Simulator(1) as sim:
        (s,) = simulate_and_score(sim, [gait], sc)
    assert s.metrics["cycles"] == 1 and s.metrics["sim_time_s"] > 0.5
    assert parse_config({"simulation": {"duration_s": 3600}}).simulation.duration_s == 3600.0
    assert replace(sc, duration_s=MIN_DURATION_S).duration_s == 0.024
