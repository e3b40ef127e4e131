"""Strategy states, frozen: GAState (the thesis GA), CMAState (CMA-ES), NSGAState (NSGA-II)."""

from __future__ import annotations

from dataclasses import dataclass, replace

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

    def told(self, fitness, metrics) -> GAState:
        """This state with the pending members' fitness and metrics filled in, in order.

        Raises ValueError unless there is one result per pending member."""
        pending = self.pending
        if len(fitness) != len(pending) or len(metrics) != len(pending):
            raise ValueError(f"told {len(fitness)} results for {len(pending)} asked genomes")
        fit = self.fitness.copy()
        fit[pending] = fitness
        told = list(self.metrics)
        for i, m in zip(pending, metrics, strict=True):
            told[i] = m
        return replace(self, fitness=fit, metrics=tuple(told))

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


@dataclass(frozen=True)
class NSGAState(GAState):
    """One generation of NSGA-II (``evolve.nsga2``): a GAState plus each member's
    objective values, non-dominated rank and crowding distance.

    After ``tell`` it holds the P survivors; between ``ask`` and ``tell`` the P parents
    followed by their P children (children's rows NaN until told). Everything is data,
    so a checkpoint restores it exactly (no replay).
    """

    objectives: np.ndarray | None = None
    """(N, n_obj) natural objective values (``objectives.values``); NaN: missing/unusable."""
    rank: np.ndarray | None = None
    """(N,) non-dominated rank, 0 = the first (Pareto) front; -1 until told."""
    crowding: np.ndarray | None = None
    """(N,) crowding distance within its front (inf at a front's extremes); NaN until told."""

    def as_dict(self) -> dict:
        """GAState's fields plus 'strategy_state': 'objectives', 'rank', 'crowding'."""
        return {
            **super().as_dict(),
            "strategy_state": {
                "objectives": np.asarray(self.objectives, dtype=np.float64),
                "rank": np.asarray(self.rank, dtype=np.int64),
                "crowding": np.asarray(self.crowding, dtype=np.float64),
            },
        }

    @classmethod
    def from_dict(cls, data: dict) -> NSGAState:
        """The state of a checkpoint written by ``as_dict``.

        Raises ValueError for a checkpoint of another strategy, or arrays whose lengths
        do not match its population.
        """
        base = GAState.from_dict(data)
        extra = data.get("strategy_state") or {}
        if set(extra) != {"objectives", "rank", "crowding"}:
            raise ValueError("not an NSGA-II checkpoint (it lacks the NSGA-II state)")
        objectives = np.asarray(extra["objectives"], dtype=np.float64)
        rank = np.asarray(extra["rank"], dtype=np.int64)
        crowding = np.asarray(extra["crowding"], dtype=np.float64)
        n = len(base.population)
        if (
            objectives.ndim != 2
            or len(objectives) != n
            or rank.shape != (n,)
            or (crowding.shape != (n,))
        ):
            raise ValueError(f"NSGA-II state arrays do not match its {n} members")
        return cls(
            base.population,
            base.fitness,
            base.metrics,
            objectives=objectives,
            rank=rank,
            crowding=crowding,
        )
