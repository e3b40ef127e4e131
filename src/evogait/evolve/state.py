"""Strategy states, frozen: GAState (the thesis GA), CMAState (CMA-ES), NSGAState (NSGA-II)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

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


class _StrategyState(GAState):
    """A GAState plus a strategy's own arrays, checkpointed as 'strategy_state'.

    Subclasses name them in ``EXTRA`` (field -> numpy dtype; a 0-d int field is read back
    as a Python int) and ``WHAT``/``ARTICLE`` (the strategy, for the refusal of another
    strategy's checkpoint).
    """

    EXTRA: ClassVar[dict[str, type]] = {}
    WHAT: ClassVar[str] = ""
    ARTICLE: ClassVar[str] = "a"

    def as_dict(self) -> dict:
        """GAState's fields plus 'strategy_state': the ``EXTRA`` fields as arrays."""
        extra = {k: np.asarray(getattr(self, k), dtype=t) for k, t in self.EXTRA.items()}
        return {**super().as_dict(), "strategy_state": extra}

    @classmethod
    def from_dict(cls, data: dict):
        """The state of a checkpoint written by ``as_dict``.

        Raises ValueError for a checkpoint of another strategy (or one ``_check`` refuses).
        """
        base = GAState.from_dict(data)
        extra = data.get("strategy_state") or {}
        if set(extra) != set(cls.EXTRA):
            what = f"{cls.ARTICLE} {cls.WHAT}"
            raise ValueError(f"not {what} checkpoint (it lacks the {cls.WHAT} state)")
        fields = {}
        for key, dtype in cls.EXTRA.items():
            value = np.asarray(extra[key], dtype=dtype)
            fields[key] = int(value) if value.ndim == 0 and dtype is np.int64 else value
        cls._check(len(base.population), fields)
        return cls(base.population, base.fitness, base.metrics, **fields)

    @classmethod
    def _check(cls, n: int, fields: dict) -> None:
        """Refuse extra arrays that do not fit a population of ``n`` (default: none)."""


@dataclass(frozen=True)
class CMAState(_StrategyState):
    """One generation of CMA-ES (``evolve.cmaes``): a GAState plus what rebuilds pycma.

    pycma's object is not data, so the state keeps what recreates it exactly: the stage's
    start mean, its sampler seed and the fitness of every generation told in this stage
    (replayed through ask/tell on resume, no physics). ``population`` is the generation
    CMA asked last, in its order. Size: (generations of the stage) x P floats of history,
    e.g. 1000 x 100 x 8 bytes = 0.8 MB, plus the (M, T) mean. Replay costs what pycma's
    own ask/tell cost: about 23 ms a generation for 400 genes x 100 (measured on a shared
    2-core machine), so about 23 s to resume at generation 1000 of a stage.
    """

    EXTRA: ClassVar[dict[str, type]] = {"mean": np.float64, "seed": np.int64, "history": np.float64}
    WHAT: ClassVar[str] = "CMA-ES"

    mean: np.ndarray | None = None
    """(M, T) start mean in ticks of this stage (the start gait or the last stage's best)."""
    seed: int = 0
    """Seed of CMA's sampler for this stage (0: not drawn yet, CMA not started)."""
    history: np.ndarray | None = None
    """(G, P) fitness of the G generations told in this stage (the last is ``fitness``)."""


@dataclass(frozen=True)
class NSGAState(_StrategyState):
    """One generation of NSGA-II (``evolve.nsga2``): a GAState plus each member's
    objective values, non-dominated rank and crowding distance.

    After ``tell`` it holds the P survivors; between ``ask`` and ``tell`` the P parents
    followed by their P children (children's rows NaN until told). Everything is data,
    so a checkpoint restores it exactly (no replay).
    """

    EXTRA: ClassVar[dict[str, type]] = {
        "objectives": np.float64,
        "rank": np.int64,
        "crowding": np.float64,
    }
    WHAT: ClassVar[str] = "NSGA-II"
    ARTICLE: ClassVar[str] = "an"

    objectives: np.ndarray | None = None
    """(N, n_obj) natural objective values (``objectives.values``); NaN: missing/unusable."""
    rank: np.ndarray | None = None
    """(N,) non-dominated rank, 0 = the first (Pareto) front; -1 until told."""
    crowding: np.ndarray | None = None
    """(N,) crowding distance within its front (inf at a front's extremes); NaN until told."""

    @classmethod
    def _check(cls, n: int, fields: dict) -> None:
        objectives, rank, crowding = fields["objectives"], fields["rank"], fields["crowding"]
        if (
            objectives.ndim != 2
            or len(objectives) != n
            or rank.shape != (n,)
            or (crowding.shape != (n,))
        ):
            raise ValueError(f"NSGA-II state arrays do not match its {n} members")
