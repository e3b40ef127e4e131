"""CMA-ES (pycma) as a strategy: init / ask / tell over a frozen ``CMAState``.

The genome (M, T) of ticks is flattened and searched in a normalised space
x = (genome - mean) / (hi - lo), where ``mean`` is the stage's start (the start gait, or
the previous stage's best: each stage of the mass curriculum restarts CMA there) and
CMA's box constraint (pycma's ``bounds``) keeps every gene within [lo, hi]. The initial
step size is ``search.cmaes.sigma0`` (a fraction of the tick range), the population
``search.population_size``; every member is evaluated every generation.

Randomness: CMA samples from its own ``numpy.random.Generator`` (pycma's ``randn``
option), seeded at a stage's first ask from the runner's ``default_rng([seed, s, 0])``,
so a positive seed per (seed, stage); numpy's global state is never used (pycma's
``seed`` option would seed it, so it is left unset).

State: pycma's object is not data. The state keeps the stage's mean, the sampler seed and
the fitness of every generation told in this stage; the object is rebuilt by creating it
again and replaying ask/tell on that history (no physics), which asks bit-identically
what the uninterrupted one asks (checked on every rebuild against the stored
population). Within a process the live object is cached, so replay happens only on
resume. pycma minimises: it is told -fitness, with NaN and -inf (unstable physics) mapped
to ``PENALTY``.

Example:
  >>> import numpy as np
  >>> from evogait.evolve.config import parse_config
  >>> strategy = CMAES(parse_config({"strategy": "cmaes", "population_size": 6}).search)
  >>> base = np.full((3, 4), 512.0)
  >>> state = strategy.init(strategy.initial_population(np.random.default_rng(0), base))
  >>> genomes, state = strategy.ask(np.random.default_rng(1), state)
  >>> state = strategy.tell(genomes, -np.abs(genomes - 500).mean((1, 2)), [{}] * 6, state)
  >>> genomes.shape, state.history.shape
  ((6, 3, 4), (1, 6))
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from evogait.evolve.ga import TICK_HI, TICK_LO, diversity, initial_population
from evogait.evolve.state import CMAState

PENALTY = 1e12
"""What CMA is told (it minimises) for a NaN or -inf fitness: worse than any real gait."""

_REPLAYED: dict[tuple, tuple] = {}
"""The last replay ``check_told`` made (key -> (pycma object, X)), used once by the ask
that follows, so a resume replays a stage's history once, not twice."""


def _replay_key(state: CMAState) -> tuple:
    return (state.seed, state.mean.tobytes(), state.history.tobytes(), state.population.tobytes())


def cma_values(fitness: np.ndarray) -> list[float]:
    """pycma's objective values of ``fitness``: -fitness, non-finite ones ``PENALTY``."""
    f = -np.asarray(fitness, dtype=np.float64)
    return [float(v) for v in np.where(np.isfinite(f), f, PENALTY)]


class CMAES:
    """CMA-ES over the flattened genome, in the same init / ask / tell seam as ThesisGA."""

    name = "cmaes"
    state_class = CMAState

    def __init__(self, cfg: Any, lo: float = TICK_LO, hi: float = TICK_HI):
        """Args: cfg: the search settings (a ``SearchConfig``); lo, hi: gene bounds."""
        self.cfg = cfg
        self.lo, self.hi = lo, hi
        self.scale = hi - lo
        self._live: tuple | None = None  # (seed, history, asked X or None, es)

    def initial_population(self, rng: np.random.Generator, base: np.ndarray) -> np.ndarray:
        """``base`` repeated (no draws): CMA starts at it; its first ask samples around it.

        From scratch (``init.source = "random"``): the thesis GA's random generation 0
        (the same draws), whose first member becomes CMA's mean."""
        if self.cfg.init.source == "random":
            return initial_population(rng, self.cfg, base, self.lo, self.hi)
        return np.repeat(np.asarray(base, dtype=np.float64)[None], self.cfg.population_size, 0)

    def init(self, population: np.ndarray, fitness: np.ndarray | None = None) -> CMAState:
        """A stage's state: CMA not started, its mean the best of ``population``.

        Args:
          population: (P, M, T) the stage's start (the run's start population, best first,
            or the previous stage's last generation).
          fitness: that population's fitness (None: its first member is the best).
        """
        population = np.asarray(population, dtype=np.float64)
        n = len(population)
        best = 0
        if fitness is not None:
            best = int(np.argmax(np.where(np.isfinite(fitness), fitness, -np.inf)))
        return CMAState(
            population,
            np.full(n, np.nan),
            (None,) * n,
            mean=population[best].copy(),
            seed=0,
            history=np.zeros((0, self.cfg.population_size)),
        )

    def _new(self, mean: np.ndarray, seed: int):
        import cma

        gen = np.random.Generator(np.random.PCG64(seed))
        flat = mean.ravel()
        opts = {
            "popsize": self.cfg.population_size,
            "bounds": [
                list((self.lo - flat) / self.scale),
                list((self.hi - flat) / self.scale),
            ],
            "randn": lambda *size: gen.standard_normal(size),
            "seed": float("nan"),  # never seed numpy's global state
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
        }
        return cma.CMAEvolutionStrategy(np.zeros(flat.size), self.cfg.cmaes.sigma0, opts)

    def _ticks(self, xs: list[np.ndarray], mean: np.ndarray) -> np.ndarray:
        g = mean.ravel() + self.scale * np.asarray(xs, dtype=np.float64)
        return np.clip(g, self.lo, self.hi).reshape(len(xs), *mean.shape)

    def replay(self, state: CMAState):
        """(pycma object, its last asked X) rebuilt from ``state``'s seed, mean and history.

        Raises ValueError when the replay does not ask ``state.population`` again (a
        different pycma, or a state that is not CMA's).
        """
        es, xs = self._new(state.mean, state.seed), None
        for row in state.history:
            xs = es.ask()
            es.tell(xs, cma_values(row))
        if xs is not None and not np.array_equal(self._ticks(xs, state.mean), state.population):
            raise ValueError(
                "CMA-ES state does not replay to its population (another pycma version?)"
            )
        return es, xs

    def check_told(self, state: CMAState, rows: Sequence[dict]) -> None:
        """Refuse a told state (a checkpoint's) that this CMA did not reach.

        Each generation of its history must have the mean and worst fitness its stage's
        log row has (``rows``, in order), and replaying the history must ask its
        population again. Raises ValueError naming which does not hold.
        """
        for k, (fit, row) in enumerate(zip(state.history, rows, strict=False)):
            finite = fit[np.isfinite(fit)]
            mean = float(finite.mean()) if finite.size else None
            worst = float(finite.min()) if finite.size else None
            if row.get("mean_fitness", mean) != mean or row.get("worst_fitness", worst) != worst:
                raise ValueError(f"CMA-ES history of generation {k} is not the one logged")
        replayed = self.replay(state)
        _REPLAYED.clear()
        _REPLAYED[_replay_key(state)] = replayed

    def _matches(self, state: CMAState, asked: bool) -> bool:
        if self._live is None:
            return False
        seed, history, xs, _ = self._live
        return (
            seed == state.seed
            and (xs is not None) == asked
            and np.array_equal(history, state.history, equal_nan=True)
        )

    def ask(self, rng: np.random.Generator, state: CMAState) -> tuple[np.ndarray, CMAState]:
        """Genomes to evaluate (the whole generation) and the state holding them.

        Draws from ``rng`` only at a stage's first ask (CMA's sampler seed); asked but not
        told, it asks the same members again.
        """
        seed = state.seed
        if seed and state.pending.size:  # asked, not told yet
            return state.population[state.pending], state
        if not seed:
            seed = int(rng.integers(1, 2**31 - 1))
            es = self._new(state.mean, seed)
        elif self._matches(state, asked=False):
            es = self._live[3]
        else:  # a resumed run: rebuilt by replaying the stage's history (once)
            es, _ = _REPLAYED.pop(_replay_key(state), None) or self.replay(state)
        xs = es.ask()
        genomes = self._ticks(xs, state.mean)
        self._live = (seed, state.history, xs, es)
        n = len(genomes)
        new = replace(
            state,
            population=genomes,
            fitness=np.full(n, np.nan),
            metrics=(None,) * n,
            seed=seed,
        )
        return genomes, new

    def tell(
        self,
        genomes: np.ndarray,
        fitness: np.ndarray,
        metrics: Sequence[dict],
        state: CMAState,
    ) -> CMAState:
        """The state with the generation's fitness and metrics, CMA updated by them."""
        pending = state.pending
        if len(genomes) != len(state.population) or len(fitness) != len(state.population):
            raise ValueError(f"told {len(fitness)} results for {len(pending)} asked genomes")
        if not state.seed or len(pending) != len(state.population):
            raise ValueError("CMA-ES is told only a whole generation it asked")
        if self._matches(state, asked=True):
            _, _, xs, es = self._live
        else:
            es, _ = self.replay(state)
            xs = es.ask()
            if not np.array_equal(self._ticks(xs, state.mean), state.population):
                raise ValueError("CMA-ES was told results of genomes it did not ask")
        fitness = np.asarray(fitness, dtype=np.float64)
        es.tell(xs, cma_values(fitness))
        history = np.concatenate([state.history, fitness[None]])
        self._live = (state.seed, history, None, es)
        return replace(state, fitness=fitness.copy(), metrics=tuple(metrics), history=history)

    def diversity(self, state: CMAState) -> float:
        """Mean over genes of the population's standard deviation, in ticks."""
        return diversity(state.population)


__all__ = ["CMAES", "PENALTY", "cma_values"]
