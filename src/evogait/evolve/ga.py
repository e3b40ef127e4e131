"""The thesis' genetic algorithm (chapter 4) as a strategy: init / ask / tell over GAState.

No I/O, no loop and no evaluation here; ``evolve.runner`` owns the loop (ask, evaluate,
tell, save, log). Genomes are (M, T) matrices of AX-12 ticks for the gait motors (thesis
eq. 3.3); a population is (P, M, T). All randomness comes from the ``rng`` passed in,
with the draw order of ``evolve.operators``.

Example:
  >>> import numpy as np
  >>> from evogait.evolve.config import QUICK
  >>> strategy = ThesisGA(QUICK.search)
  >>> base = np.full((12, 40), 512.0)
  >>> state = strategy.init(strategy.initial_population(np.random.default_rng(0), base))
  >>> genomes, state = strategy.ask(np.random.default_rng(1), state)
  >>> state = strategy.tell(genomes, np.zeros(len(genomes)), [{}] * len(genomes), state)
  >>> genomes, state = strategy.ask(np.random.default_rng(2), state)
  >>> len(genomes)  # the children; the 3 elites keep their fitness and metrics
  21
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from evogait import units
from evogait.evolve import operators as ops
from evogait.evolve.state import GAState

TICK_LO, TICK_HI = 0.0, float(units.TICKS_MAX)
"""Default gene bounds: the AX-12's range in ticks (a problem's ``lo``/``hi``)."""


def initial_population(
    rng: np.random.Generator,
    cfg: Any,
    base: np.ndarray,
    lo: float = TICK_LO,
    hi: float = TICK_HI,
) -> np.ndarray:
    """Generation 0 from a base genome (thesis 4.1).

    'gait' (and 'population' when the earlier population is smaller than needed): the
    base itself plus mutated copies at ``init.mutation_rate`` (``ops.mutated_copies``).
    'random': uniform per motor within the base's range widened by 30 ticks.

    Args:
      rng: random generator.
      cfg: the search settings (a ``SearchConfig``).
      base: (M, T) genome.
      lo, hi: gene bounds.

    Returns:
      (P, M, T) population clipped to [lo, hi].
    """
    p = cfg.population_size
    if cfg.init.source == "random":
        low = base.min(axis=1, keepdims=True) - 30.0
        high = base.max(axis=1, keepdims=True) + 30.0
        pop = ops.random_population(rng, p, 0.0, 1.0, base.shape) * (high - low) + low
    else:
        pop = ops.mutated_copies(
            rng,
            base,
            p,
            cfg.mutation,
            cfg.init.mutation_rate,
            cfg.mutation_sigma,
            min_step=cfg.mutation_min_step,
        )
    return np.clip(pop, lo, hi)


def _breed(
    rng: np.random.Generator,
    population: np.ndarray,
    fitness: np.ndarray,
    cfg: Any,
    lo: float = TICK_LO,
    hi: float = TICK_HI,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """(indices kept, children) of the next generation (thesis 4.3-4.5)."""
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
        children.append(child_of(rng, population[main], population[second], cfg, lo, hi))
    return keep, children


def child_of(
    rng: np.random.Generator,
    main: np.ndarray,
    second: np.ndarray,
    cfg: Any,
    lo: float = TICK_LO,
    hi: float = TICK_HI,
) -> np.ndarray:
    """``ops.make_child`` with the ``[search]`` crossover, mutation and closure settings."""
    return ops.make_child(
        rng,
        main,
        second,
        crossover_kind=cfg.crossover,
        mutation_kind=cfg.mutation,
        min_range=cfg.crossover_min_range,
        rate=cfg.mutation_rate,
        sigma=cfg.mutation_sigma,
        min_step=cfg.mutation_min_step,
        closure_strength=cfg.closure_strength,
        lo=lo,
        hi=hi,
    )


def next_generation(
    rng: np.random.Generator, population: np.ndarray, fitness: np.ndarray, cfg: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Elites plus children (thesis 4.3-4.5).

    Elites (the best ``num_elites``) go unchanged into the next generation, with their
    fitness. Each child has two parents, chosen by tournament (or, for 'group_winners',
    at random among the group winners, who also replace the elites); the fitter parent is
    the main parent of the constrained crossover. Then mutation and cycle closure.

    Returns:
      (population (P, M, T), fitness (P,)) where children's fitness is NaN (to evaluate).
    """
    keep, children = _breed(rng, population, fitness, cfg)
    new_pop = population[keep]
    if children:
        new_pop = np.concatenate([new_pop, np.stack(children)])
    new_fit = np.concatenate([fitness[keep], np.full(len(children), np.nan)])
    return new_pop, new_fit


def diversity(population: np.ndarray) -> float:
    """Mean over genes of the population's standard deviation, in ticks."""
    return float(population.std(axis=0).mean())


class ThesisGA:
    """The thesis GA as an ask/tell strategy (evosax/pycma style) over a frozen GAState.

    ``ask`` returns the members to evaluate: a fresh state's whole population (no draws),
    else the children of the next generation; the elites keep their fitness and metrics
    in the state ('group_winners' re-evaluates its winners). ``tell`` fills them in.
    """

    name = "thesis_ga"
    state_class = GAState
    """What ``from_dict`` rebuilds a checkpoint's state as."""

    def __init__(self, cfg: Any, lo: float = TICK_LO, hi: float = TICK_HI):
        """Args: cfg: the search settings (a ``SearchConfig``); lo, hi: gene bounds."""
        self.cfg = cfg
        self.lo, self.hi = lo, hi

    def initial_population(self, rng: np.random.Generator, base: np.ndarray) -> np.ndarray:
        """Generation 0 around ``base`` (``initial_population``)."""
        return initial_population(rng, self.cfg, base, self.lo, self.hi)

    def init(self, population: np.ndarray, fitness: np.ndarray | None = None) -> GAState:
        """A state of ``population``, none of it evaluated yet (``fitness``, the previous
        stage's, is not used: the GA hands over the whole population)."""
        n = len(population)
        return GAState(np.asarray(population), np.full(n, np.nan), (None,) * n)

    def ask(self, rng: np.random.Generator, state: GAState) -> tuple[np.ndarray, GAState]:
        """Genomes to evaluate, and the state holding the whole (partly evaluated) generation.

        Draws: none when ``state`` has members still to evaluate; else those of the
        selection, then of ``ops.make_child`` per child, in order.
        """
        pending = state.pending
        if pending.size:
            return state.population[pending], state
        keep, children = _breed(rng, state.population, state.fitness, self.cfg, self.lo, self.hi)
        fitness, metrics = state.fitness[keep], tuple(state.metrics[i] for i in keep)
        if self.cfg.selection == "group_winners":
            # Group winners are re-evaluated (cheap, keeps it simple).
            fitness, metrics = np.full(len(keep), np.nan), (None,) * len(keep)
        pop = state.population[keep]
        if children:
            pop = np.concatenate([pop, np.stack(children)])
        new = GAState(
            pop,
            np.concatenate([fitness, np.full(len(children), np.nan)]),
            metrics + (None,) * len(children),
        )
        return new.population[new.pending], new

    def tell(
        self,
        genomes: np.ndarray,
        fitness: np.ndarray,
        metrics: Sequence[dict],
        state: GAState,
    ) -> GAState:
        """The state with the asked members' fitness and metrics filled in, in ask order."""
        if len(genomes) != len(state.pending):
            raise ValueError(f"told {len(fitness)} results for {len(state.pending)} asked genomes")
        return state.told(fitness, metrics)

    def diversity(self, state: GAState) -> float:
        """Mean over genes of the population's standard deviation, in ticks."""
        return diversity(state.population)


__all__ = ["GAState", "ThesisGA", "diversity", "initial_population", "next_generation"]
