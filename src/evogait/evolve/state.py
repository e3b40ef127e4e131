"""GAState: the thesis GA's population, its fitness and its members' metrics, frozen."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GAState:
    """One generation of the thesis GA; checkpointed as it is (``as_dict``/``from_dict``).

    Update with ``dataclasses.replace``; arrays are never modified in place.
    """

    population: np.ndarray
    """(P, M, T) genomes."""
    fitness: np.ndarray
    """(P,) fitness; NaN marks a member not evaluated yet (asked, not told)."""
    metrics: tuple[dict | None, ...]
    """Each member's metrics (None until told): elites carry theirs into the next generation."""

    @property
    def pending(self) -> np.ndarray:
        """Indices of the members still to evaluate, in order."""
        return np.flatnonzero(np.isnan(self.fitness))

    def as_dict(self) -> dict:
        """The checkpoint fields: 'population', 'fitness', 'metrics' (a list)."""
        return {
            "population": self.population,
            "fitness": self.fitness,
            "metrics": list(self.metrics),
        }

    @classmethod
    def from_dict(cls, data: dict) -> GAState:
        """The state of a checkpoint (``as_dict`` or a v1/v2 checkpoint's state dict)."""
        fitness = np.asarray(data["fitness"], dtype=np.float64)
        return cls(np.asarray(data["population"]), fitness, tuple(data["metrics"]))

    def best_index(self) -> int:
        """Index of the fittest evaluated member (the lowest on ties; -inf/NaN never win)."""
        return int(np.argmax(np.where(np.isfinite(self.fitness), self.fitness, -np.inf)))


@dataclass(frozen=True)
class CMAState(GAState):
    """One generation of CMA-ES (``evolve.cmaes``): a GAState plus what rebuilds pycma.

    pycma's object is not data, so the state keeps what recreates it exactly: the stage's
    start mean, its sampler seed and the fitness of every generation told in this stage
    (replayed through ask/tell on resume, no physics). ``population`` is the generation
    CMA asked last, in its order. Size: (generations of the stage) x P floats of history,
    e.g. 1000 x 100 x 8 bytes = 0.8 MB, plus the (M, T) mean. Replay costs what pycma's
    own ask/tell cost: about 23 ms a generation for 400 genes x 100 (measured on a shared
    2-core machine), so about 23 s to resume at generation 1000 of a stage.
    """

    mean: np.ndarray | None = None
    """(M, T) start mean in ticks of this stage (the start gait or the last stage's best)."""
    seed: int = 0
    """Seed of CMA's sampler for this stage (0: not drawn yet, CMA not started)."""
    history: np.ndarray | None = None
    """(G, P) fitness of the G generations told in this stage (the last is ``fitness``)."""

    def as_dict(self) -> dict:
        """GAState's fields plus 'strategy_state': 'mean', 'seed', 'history' arrays."""
        return {
            **super().as_dict(),
            "strategy_state": {
                "mean": np.asarray(self.mean, dtype=np.float64),
                "seed": np.asarray(self.seed, dtype=np.int64),
                "history": np.asarray(self.history, dtype=np.float64),
            },
        }

    @classmethod
    def from_dict(cls, data: dict) -> CMAState:
        """The state of a checkpoint written by ``as_dict``."""
        base = GAState.from_dict(data)
        extra = data.get("strategy_state") or {}
        if set(extra) != {"mean", "seed", "history"}:
            raise ValueError("not a CMA-ES checkpoint (it lacks the CMA-ES state)")
        return cls(
            base.population,
            base.fitness,
            base.metrics,
            mean=np.asarray(extra["mean"], dtype=np.float64),
            seed=int(extra["seed"]),
            history=np.asarray(extra["history"], dtype=np.float64),
        )
