"""Issue 13: a fixed simulated time per gait, fitness per unit time, the period as a gene."""

from __future__ import annotations

import pytest

from evogait.evaluate.base import EvalSpec
from evogait.evolve.config import ConfigError, parse_config
from evogait.fitness import FitnessConfig
from evogait.gait import original_gait
from evogait.score import simulate_and_score
from evogait.sim.config import MAX_SIMULATED_S
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario


def test_a_timed_scenario_plays_exactly_its_duration_whatever_the_period():
    fast = original_gait(seconds_per_phase=0.2)
    slow = original_gait(seconds_per_phase=0.4)
    sc = Scenario(duration_s=1.5, stop_on_fall=False)
    dt = sc.robot.sim_dt
    with Simulator(1) as sim:
        scored = simulate_and_score(sim, [fast, slow], sc, FitnessConfig(distance="speed"))
    settle = round(sc.settle_s / dt)
    for s in scored:
        assert s.metrics["sim_steps"] == settle + round(1.5 / dt) + 1
        assert s.metrics["play_s"] == pytest.approx(1.5)
        assert s.metrics["sim_time_s"] == pytest.approx(1.5)
        assert s.metrics["speed_m_s"] == pytest.approx(s.metrics["dx_m"] / 1.5)
        fall = s.metrics["fall_penalty_m"]  # default weights: fall 1, the rest 0
        assert s.fitness == pytest.approx((s.metrics["straightness_m"] - fall) / 1.5)


def test_the_default_scenario_keeps_its_metrics_keys():
    spec = EvalSpec(num_cycles=1)
    assert spec.scenario(0.58).duration_s is None
    with Simulator(1) as sim:
        (s,) = simulate_and_score(sim, [original_gait(seconds_per_phase=0.2)], spec.scenario(0.58))
    assert "speed_m_s" not in s.metrics and "play_s" not in s.metrics


@pytest.mark.parametrize("value", [0.0, -1.0, MAX_SIMULATED_S * 2])
def test_duration_out_of_range_is_one_line(value):
    with pytest.raises(ConfigError) as exc:
        parse_config({"simulation": {"duration_s": value}})
    assert "simulation.duration_s" in str(exc.value) and "\n" not in str(exc.value)


def test_default_config_has_no_duration():
    cfg = parse_config({})
    assert cfg.simulation.duration_s is None and cfg.fitness.distance == "straightness"


def test_the_heading_weight_takes_the_absolute_turn_off_and_zero_changes_nothing():
    spec = EvalSpec(num_cycles=1)
    with Simulator(1) as sim:
        (s,) = simulate_and_score(sim, [original_gait(seconds_per_phase=0.2)], spec.scenario(0.58))
    from evogait.fitness import fitness_of

    m, cont = s.metrics, s.metrics["cycle_continuity_rad"]
    plain = fitness_of(m, cont, FitnessConfig())
    assert plain == s.fitness
    turned = fitness_of(m, cont, FitnessConfig(heading=0.5))
    assert turned == pytest.approx(plain - 0.5 * abs(m["heading_change_deg"]))
    assert abs(m["heading_change_deg"]) > 0  # the test measures something
    timed = {**m, "play_s": 2.0}
    speed = fitness_of(timed, cont, FitnessConfig(distance="speed", heading=0.5))
    base = fitness_of(timed, cont, FitnessConfig(distance="speed"))
    assert speed == pytest.approx(base - 0.5 * abs(m["heading_change_deg"]))  # not per second
