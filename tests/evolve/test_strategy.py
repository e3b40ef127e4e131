"""The thesis GA as an ask/tell strategy: same draws as the operators, elites keep metrics."""

from __future__ import annotations

import numpy as np
import pytest

from evogait.evolve import STRATEGIES, ga, make_strategy
from evogait.evolve.config import parse_config
from evogait.evolve.state import GAState

CFG = parse_config({"population_size": 6, "num_elites": 2, "tournament_size": 2}).search
BASE = np.tile(np.linspace(400.0, 600.0, 8), (3, 1))  # (M=3, T=8)


def _told(strategy, state, fitness=None):
    genomes, state = strategy.ask(np.random.default_rng(1), state)
    fitness = np.linspace(0, 1, len(genomes)) if fitness is None else fitness
    # What every strategy may read: the repertoire's survival, power and descriptors too.
    metrics = [
        {"id": float(f), "fell": False, "unstable": False, "energy_j": 1.0, "sim_time_s": 2.0,
         "time_to_fall_s": None, "forward_speed_m_s": 0.1 * float(f), "turn_rate_deg_s": 0.0}
        for f in fitness
    ]  # fmt: skip
    return strategy.tell(genomes, np.asarray(fitness, float), metrics, state)


def test_a_fresh_state_asks_its_whole_population_without_drawing():
    strategy = ga.ThesisGA(CFG)
    pop = strategy.initial_population(np.random.default_rng(0), BASE)
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    genomes, state = strategy.ask(rng, strategy.init(pop))
    np.testing.assert_array_equal(genomes, pop)
    assert rng.bit_generator.state == before
    assert state.pending.tolist() == list(range(6))


def test_initial_population_is_the_base_and_mutated_copies():
    pop = ga.initial_population(np.random.default_rng(0), CFG, BASE)
    from evogait.evolve import operators as ops

    copies = ops.mutated_copies(
        np.random.default_rng(0), BASE, 6, CFG.mutation, CFG.init.mutation_rate,
        CFG.mutation_sigma, min_step=CFG.mutation_min_step,
    )  # fmt: skip
    np.testing.assert_array_equal(pop, np.clip(copies, 0, 1023))


@pytest.mark.parametrize("selection", ["tournament", "group_winners"])
def test_ask_draws_as_next_generation_and_elites_keep_their_metrics(selection):
    cfg = CFG.model_copy(update={"selection": selection})
    strategy = ga.ThesisGA(cfg)
    pop = strategy.initial_population(np.random.default_rng(0), BASE)
    fitness = [0.1, 0.5, -np.inf, 0.3, 0.2, 0.0]
    state = _told(strategy, strategy.init(pop), fitness)
    genomes, asked = strategy.ask(np.random.default_rng([0, 0, 1]), state)
    new_pop, new_fit = ga.next_generation(
        np.random.default_rng([0, 0, 1]), pop, np.array(fitness), cfg
    )
    np.testing.assert_array_equal(asked.population, new_pop)
    if selection == "tournament":
        np.testing.assert_array_equal(asked.fitness, new_fit)
        assert [m["id"] for m in asked.metrics[:2]] == [0.5, 0.3]  # the elites, best first
        assert len(genomes) == 4
    else:  # group winners are evaluated again
        assert np.isnan(asked.fitness).all() and len(genomes) == 6
    told = strategy.tell(genomes, np.arange(len(genomes), dtype=float), [{}] * len(genomes), asked)
    assert not np.isnan(told.fitness).any() and None not in told.metrics


def test_tell_refuses_a_wrong_number_of_results():
    strategy = ga.ThesisGA(CFG)
    genomes, state = strategy.ask(np.random.default_rng(0), strategy.init(np.stack([BASE] * 6)))
    with pytest.raises(ValueError, match="6 asked"):
        strategy.tell(genomes[:2], np.zeros(2), [{}] * 2, state)


def test_state_round_trips_through_its_checkpoint_fields():
    state = GAState(np.stack([BASE] * 2), np.array([1.0, -np.inf]), ({"a": 1}, None))
    back = GAState.from_dict(state.as_dict())
    np.testing.assert_array_equal(back.population, state.population)
    np.testing.assert_array_equal(back.fitness, state.fitness)
    assert back.metrics == state.metrics and back.best_index() == 0


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_every_registered_strategy_runs_a_generation(name):
    # the repertoire's CMA-MAE emitters need 2 genomes each: 3 of the 6
    cfg = CFG.model_copy(
        update={"repertoire": CFG.repertoire.model_copy(update={"num_emitters": 3})}
    )
    strategy = make_strategy(name, cfg)
    state = strategy.init(strategy.initial_population(np.random.default_rng(0), BASE))
    for _ in range(2):
        state = _told(strategy, state)
    assert state.population.shape == (6, *BASE.shape)
