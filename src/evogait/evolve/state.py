"""Strategy states, frozen: GAState (the thesis GA), CMAState (CMA-ES), NSGAState (NSGA-II)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np


@dataclass(frozen=True)
class Expected:
    """What a run's config implies of the state its checkpoint of one generation holds."""

    population_size: int
    """P, the members a told state holds."""
    genome_shape: tuple[int, ...]
    """(M, T) of one genome."""
    lo: float
    hi: float
    """Gene bounds of the run's strategy."""
    generations_told: int
    """Generations told in the checkpoint's stage (its generation + 1)."""
    num_objectives: int = 0
    """NSGA-II's objectives (0 for other strategies)."""


def _why_not(name: str, a: Any, dtype: type, shape: tuple, finite: str = "finite") -> str | None:
    """Why array ``a`` is not a ``dtype`` array of ``shape`` with ``finite`` values
    ('finite', 'no_nan': -inf/inf allowed, 'told': no NaN and no +inf), or None."""
    if not isinstance(a, np.ndarray) or a.dtype != np.dtype(dtype):
        return f"{name} is not {np.dtype(dtype).name}"
    if a.shape != shape:
        return f"{name} shape {a.shape} != {shape}"
    if a.dtype.kind == "f":
        bad = {
            "finite": ~np.isfinite(a),
            "no_nan": np.isnan(a),
            "told": np.isnan(a) | (a == np.inf),
        }[finite]
        if bad.any():
            return f"{name} holds {'NaN or inf' if finite == 'finite' else 'NaN'} values"
    return None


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

    EXTRA: ClassVar[dict[str, type]] = {}
    """A strategy's own arrays, field -> dtype (none for the thesis GA)."""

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

    @classmethod
    def check_told(cls, data: dict, expect: Expected):
        """The told state a checkpoint of a run holds, every array checked first.

        ``data`` is a checkpoint's state dict: the population, fitness, metrics and exactly
        this class's ``EXTRA`` arrays, each of its dtype, shape and range as ``expect``
        implies (``_check``), with every member told. Nothing is cast or repaired.

        Returns:
          The state (``from_dict``). Raises ValueError naming the first thing that is not.
        """
        p, shape = expect.population_size, (expect.population_size, *expect.genome_shape)
        pop, fit = data.get("population"), data.get("fitness")
        why = _why_not("population", pop, np.float64, shape) or _why_not(
            "fitness", fit, np.float64, (p,), "told"
        )
        if why:
            raise ValueError(why)
        if pop.size and (pop.min() < expect.lo or pop.max() > expect.hi):
            raise ValueError(f"population genes outside [{expect.lo:g}, {expect.hi:g}]")
        metrics = data.get("metrics")
        if not isinstance(metrics, list | tuple) or len(metrics) != p:
            raise ValueError(f"not {p} members' metrics")
        if not all(isinstance(m, dict) for m in metrics):
            raise ValueError("a member without metrics (not told)")
        extra = data.get("strategy_state") or {}
        if set(extra) != set(cls.EXTRA):
            have = ", ".join(sorted(extra)) or "none"
            want = ", ".join(sorted(cls.EXTRA)) or "none"
            raise ValueError(f"strategy arrays {have}, expected {want}")
        for key, dtype in cls.EXTRA.items():
            if not isinstance(extra[key], np.ndarray) or extra[key].dtype != np.dtype(dtype):
                raise ValueError(f"strategy array {key} is not {np.dtype(dtype).name}")
        state = cls.from_dict(data)
        cls._check_told(state, expect)
        return state

    @classmethod
    def _check_told(cls, state, expect: Expected) -> None:
        """Refuse a strategy's arrays that do not fit ``expect`` (default: none)."""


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

    @classmethod
    def _check_told(cls, state: CMAState, expect: Expected) -> None:
        why = _why_not("mean", state.mean, np.float64, expect.genome_shape) or _why_not(
            "history",
            state.history,
            np.float64,
            (expect.generations_told, expect.population_size),
            "told",
        )
        if why:
            raise ValueError(f"CMA-ES {why}")
        if state.mean.size and (state.mean.min() < expect.lo or state.mean.max() > expect.hi):
            raise ValueError(f"CMA-ES mean outside [{expect.lo:g}, {expect.hi:g}]")
        if not isinstance(state.seed, int) or not 1 <= state.seed < 2**31 - 1:
            raise ValueError("CMA-ES seed is not one CMA draws")
        if not np.array_equal(state.history[-1], state.fitness):
            raise ValueError("CMA-ES history does not end with the generation's fitness")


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

    @classmethod
    def _check_told(cls, state: NSGAState, expect: Expected) -> None:
        p = expect.population_size
        why = (
            _why_not(
                "objectives", state.objectives, np.float64, (p, expect.num_objectives), "no_nan"
            )  # fmt: skip
            or _why_not("rank", state.rank, np.int64, (p,))
            or _why_not("crowding", state.crowding, np.float64, (p,), "no_nan")
        )
        if why:
            raise ValueError(f"NSGA-II {why}")
        if np.isinf(state.objectives).any():
            raise ValueError("NSGA-II objectives hold inf values")
        if (state.rank < 0).any() or (state.crowding < 0).any():
            raise ValueError("NSGA-II rank or crowding is negative (not told)")


@dataclass(frozen=True)
class QDState(_StrategyState):
    """One generation of the repertoire (``evolve.repertoire``): a GAState (the generation's
    batch, its fitness the objective inside a cell) plus what rebuilds pyribs and the
    archive itself, as arrays.

    pyribs' scheduler and emitters are not data, so, as for CMA-ES, the state keeps what
    recreates them exactly: the stage's scheduler seed, the emitters' start points and
    every generation's results (``history``), replayed through add/ask/tell on resume (no
    physics). The archive (its filled cells) is kept too, as plain arrays, for whoever
    reads a run directory, and a replay must give it again bit for bit.
    """

    EXTRA: ClassVar[dict[str, type]] = {
        "seed": np.int64,
        "x0": np.float64,
        "initial": np.float64,
        "history": np.float64,
        "dims": np.int64,
        "cells": np.int64,
        "elites": np.float64,
        "objective": np.float64,
        "measures": np.float64,
        "survival": np.float64,
        "power_w": np.float64,
        "found": np.int64,
    }
    WHAT: ClassVar[str] = "repertoire"

    seed: int = 0
    """Seed of the stage's archive and emitters (0: not drawn yet)."""
    x0: np.ndarray | None = None
    """(E, N) start point of each emitter, genes in [0, 1023]."""
    initial: np.ndarray | None = None
    """(P, N) the stage's generation 0 (seeds and their perturbations), added as it is."""
    history: np.ndarray | None = None
    """(G, P, 3 + D) per generation and member: objective, survival, power in W, then the D
    descriptors (what the archive was told)."""
    dims: np.ndarray | None = None
    """(D,) cells per descriptor axis."""
    cells: np.ndarray | None = None
    """(F,) grid index of each filled cell, ascending."""
    elites: np.ndarray | None = None
    """(F, N) the genome in each filled cell, flattened (N genes of the genome's shape)."""
    objective: np.ndarray | None = None
    """(F,) its objective."""
    measures: np.ndarray | None = None
    """(F, D) its descriptors."""
    survival: np.ndarray | None = None
    """(F,) its survival over the generation's variants."""
    power_w: np.ndarray | None = None
    """(F,) its mean servo power in W."""
    found: np.ndarray | None = None
    """(F,) the generation of the stage it was found in."""

    def row_fields(self) -> dict:
        """The log row's repertoire fields: cells filled, coverage, QD score (sum of the
        filled cells' objectives, all >= 0) and the best cell's objective."""
        total = int(np.prod(self.dims)) if self.dims is not None and self.dims.size else 0
        filled = 0 if self.cells is None else len(self.cells)
        return {
            "cells_filled": filled,
            "coverage": filled / total if total else 0.0,
            "qd_score": float(self.objective.sum()) if filled else 0.0,
            "archive_best": float(self.objective.max()) if filled else None,
        }

    @classmethod
    def _check_told(cls, state: QDState, expect: Expected) -> None:
        p, n = expect.population_size, int(np.prod(expect.genome_shape))
        g = expect.generations_told
        if state.dims is None or state.dims.ndim != 1 or not 1 <= state.dims.size <= 3:
            raise ValueError("repertoire dims is not a grid's")
        d, f = state.dims.size, len(state.cells) if state.cells is not None else -1
        why = (
            _why_not("initial", state.initial, np.float64, (p, n))
            or _why_not("x0", state.x0, np.float64, (len(state.x0), n) if state.x0.ndim else ())
            or _why_not("history", state.history, np.float64, (g, p, 3 + d))
            or _why_not("cells", state.cells, np.int64, (f,))
            or _why_not("elites", state.elites, np.float64, (f, n))
            or _why_not("objective", state.objective, np.float64, (f,))
            or _why_not("measures", state.measures, np.float64, (f, d))
            or _why_not("survival", state.survival, np.float64, (f,))
            or _why_not("power_w", state.power_w, np.float64, (f,))
            or _why_not("found", state.found, np.int64, (f,))
        )
        if why:
            raise ValueError(f"repertoire {why}")
        for name in ("initial", "x0", "elites"):
            a = getattr(state, name)
            if a.size and (a.min() < expect.lo or a.max() > expect.hi):
                raise ValueError(f"repertoire {name} outside [{expect.lo:g}, {expect.hi:g}]")
        total = int(np.prod(state.dims))
        if (state.dims < 1).any() or (f and (state.cells.min() < 0 or state.cells.max() >= total)):
            raise ValueError("repertoire cells outside its grid")
        if f > 1 and (np.diff(state.cells) <= 0).any():
            raise ValueError("repertoire cells are not ascending and distinct")
        if not isinstance(state.seed, int) or not 1 <= state.seed < 2**31 - 64:
            raise ValueError("repertoire seed is not one it draws")
        late = f and ((state.found < 0).any() or (state.found >= g).any())
        if f and ((state.objective <= 0).any() or late):
            raise ValueError("repertoire archive holds a failed gait or a future generation")
        if not np.array_equal(state.history[-1][:, 0], state.fitness):
            raise ValueError("repertoire history does not end with the generation's objective")
