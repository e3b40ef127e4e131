"""The thesis' genetic algorithm as pure steps: initial population and next generation.

No I/O and no loop here; ``evolve.runner`` owns the loop. Genomes are (M, T) matrices of
AX-12 ticks for the gait motors (thesis eq. 3.3); a population is (P, M, T).
"""

from __future__ import annotations

import numpy as np

from evogait import units
from evogait.evolve import operators as ops
from evogait.evolve.config import RunConfig
from evogait.gait import Gait, MatrixGait

TICK_LO, TICK_HI = 0.0, float(units.TICKS_MAX)


def genome_of(gait: Gait, num_timestamps: int) -> np.ndarray:
    """(M, T) genome in ticks: the gait sampled at T timestamps."""
    table = gait.to_matrix(num_timestamps).table
    ids = np.array(gait.motor_ids)
    return units.rad_to_ticks(units.to_rad(table.T, gait.units, ids), ids).T.copy()


def gait_of(genome: np.ndarray, template: Gait) -> MatrixGait:
    """Matrix gait in ticks with the template's motors, hold pose (in ticks) and period."""
    ids = np.array(sorted(template.hold))
    hold = {}
    if ids.size:
        vals = np.array([template.hold[i] for i in ids])
        ticks = units.from_rad(units.to_rad(vals, template.units, ids), "ax12", ids)
        hold = dict(zip(ids.tolist(), ticks.tolist(), strict=True))
    return MatrixGait(
        table=np.clip(genome, TICK_LO, TICK_HI),
        motor_ids=template.motor_ids,
        units="ax12",
        period_s=template.period_s,
        hold=hold,
    )


def _mutate(rng: np.random.Generator, genome: np.ndarray, cfg: RunConfig, rate: float):
    return ops.mutate(
        rng,
        genome,
        cfg.mutation,
        rate,
        cfg.mutation_sigma,
        min_step=cfg.mutation_min_step,
    )


def initial_population(rng: np.random.Generator, cfg: RunConfig, base: np.ndarray) -> np.ndarray:
    """Generation 0 from a base genome (thesis 4.1).

    'gait' (and 'population' when the earlier population is smaller than needed): the
    base itself plus mutated copies at ``init.mutation_rate``. 'random': uniform per motor
    within the base's range widened by 30 ticks.

    Returns:
      (P, M, T) population clipped to the servo range.
    """
    p = cfg.population_size
    if cfg.init.source == "random":
        lo = base.min(axis=1, keepdims=True) - 30.0
        hi = base.max(axis=1, keepdims=True) + 30.0
        pop = ops.random_population(rng, p, 0.0, 1.0, base.shape) * (hi - lo) + lo
    else:
        pop = np.stack(
            [base] + [_mutate(rng, base, cfg, cfg.init.mutation_rate) for _ in range(p - 1)]
        )
    return np.clip(pop, TICK_LO, TICK_HI)


def next_generation(
    rng: np.random.Generator, population: np.ndarray, fitness: np.ndarray, cfg: RunConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Elites plus children (thesis 4.3-4.5).

    Elites (the best ``num_elites``) go unchanged into the next generation, with their
    fitness. Each child has two parents, chosen by tournament (or, for 'group_winners',
    at random among the group winners, who also replace the elites); the fitter parent is
    the main parent of the constrained crossover. Then mutation and cycle closure.

    Returns:
      (population (P, M, T), fitness (P,)) where children's fitness is NaN (to evaluate).
    """
    p = cfg.population_size
    if cfg.selection == "group_winners":
        keep = ops.group_winners(rng, fitness, cfg.tournament_size)
        pairs = ops.random_pairs(rng, keep, p - len(keep))
    else:
        keep = ops.elite_indices(fitness, cfg.num_elites)
        pairs = ops.tournament_pairs(rng, fitness, cfg.tournament_size, p - len(keep))
    children = []
    for a, b in pairs:
        main, second = (a, b) if fitness[a] >= fitness[b] else (b, a)
        children.append(
            ops.make_child(
                rng,
                population[main],
                population[second],
                crossover_kind=cfg.crossover,
                mutation_kind=cfg.mutation,
                min_range=cfg.crossover_min_range,
                rate=cfg.mutation_rate,
                sigma=cfg.mutation_sigma,
                min_step=cfg.mutation_min_step,
                closure_strength=cfg.closure_strength,
                lo=TICK_LO,
                hi=TICK_HI,
            )
        )
    new_pop = population[keep]
    if children:
        new_pop = np.concatenate([new_pop, np.stack(children)])
    new_fit = np.concatenate([fitness[keep], np.full(len(children), np.nan)])
    return new_pop, new_fit


def diversity(population: np.ndarray) -> float:
    """Mean over genes of the population's standard deviation, in ticks."""
    return float(population.std(axis=0).mean())
