"""Quality diversity: a repertoire of gaits over behaviour descriptors (pyribs).

A grid over D behaviour descriptors (``[search.repertoire]``: forward speed in m/s, turn
rate in deg/s, optionally lateral speed in m/s, each measured in the torso's own frame over
the rollout, ``metrics``) holds in each cell the best gait found for that behaviour, as in
MAP-Elites (Mouret & Clune 2015) and "Robots that can adapt like animals" (Cully et al.
2015). The search is pyribs' (Tjanaka et al. 2023): CMA-MAE (Fontaine & Nikolaidis 2023;
``EvolutionStrategyEmitter`` with the improvement ranker, ``mu`` selection and basic
restarts, over an archive with learning rate alpha and threshold 0) or MAP-Elites
(``GaussianEmitter``, an archive with alpha 1, gaits added one at a time). The repertoire
itself is a separate plain archive of each cell's best gait that stood.

Objective inside a cell: stay up and move smoothly. A gait that stands on fewer than
``min_survival`` of the generation's K variants (nominal: falls) or breaks the physics
fails: objective -1, below the archives' threshold 0, so it never enters a cell. Otherwise
survival / (1 + P / ``power_scale_w``), with P the mean mechanical power of the servos
(energy over walked time): in (0, 1], 1 for a gait that never falls and spends nothing.

Noise: on randomised robots a descriptor differs from variant to variant. Every member of
a generation meets the same K variants (common random numbers, ``[robust]``) and its
descriptors are the median over them (``robust.aggregate.merge_trial_metrics``), so one
odd variant does not move a gait to another cell. The archive keeps what it was told at
insertion; pyribs' authors point to re-evaluation or archive sampling for noisy domains
(Flageat et al. 2023, "Uncertain Quality-Diversity"): evogait's answer is the median over
K plus ``benchmarks/steering.py``, which re-measures chosen cells over 100 new variants.

Any representation works: a genome (its shape, e.g. the oscillator's (1, N) or the
matrix's (M, T)) is flattened into pyribs' solution, genes scaled to [0, 1].

Generation 0 of a stage evaluates the start gait, the ``seeds`` and Gaussian perturbations
of them (step ``sigma0``) and adds them to the archives; then emitter e starts at seed
e mod S (a later stage: at the e-th best of the previous stage's last batch, which its
generation 0 evaluates again at the new mass). Genes are searched as x = genome / 1023.

State: pyribs' objects are not data. ``state.QDState`` keeps the stage's seed, the
emitters' start points, generation 0 and every generation's results; the scheduler is
rebuilt by replaying add/ask/tell (no physics), which must ask the stored batch again and
give the stored archive bit for bit (checked on every rebuild). Within a process the live
scheduler is cached, so replay happens only on resume.

Example:
  >>> import numpy as np
  >>> from evogait.evolve.config import parse_config
  >>> cfg = parse_config({"search": {"strategy": "repertoire", "population_size": 4,
  ...     "repertoire": {"num_emitters": 2, "cells": [4, 3]}}}).search
  >>> strategy = Repertoire(cfg)
  >>> start = strategy.initial_population(np.random.default_rng(0), np.full((1, 5), 500.0))
  >>> state = strategy.init(start)
  >>> genomes, state = strategy.ask(np.random.default_rng(1), state)
  >>> m = {"fell": False, "unstable": False, "energy_j": 1.0, "time_to_fall_s": None,
  ...      "sim_time_s": 1.0, "forward_speed_m_s": 0.1, "turn_rate_deg_s": 5.0}
  >>> state = strategy.tell(genomes, np.zeros(4), [m] * 4, state)
  >>> state.row_fields()["cells_filled"], round(state.row_fields()["qd_score"], 4)
  (1, 0.8333)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from evogait.errors import InputError
from evogait.evolve.ga import diversity
from evogait.evolve.state import QDState
from evogait.evolve.timebase import GENE_HI


class EmptyRepertoireError(InputError, ValueError):
    """Generation 0 filled no cell: the search has nothing to start from (one line)."""


FAILED = -1.0
"""The objective of a gait that fails its cell (below the archives' threshold 0)."""
THRESHOLD_MIN = 0.0
"""The archives' threshold: only gaits that stay up (objective > 0) enter."""
METRIC_KEYS = {
    "forward_speed": "forward_speed_m_s",
    "turn_rate": "turn_rate_deg_s",
    "lateral_speed": "lateral_speed_m_s",
}
"""Descriptor name -> the metric it reads."""
FIELDS = {"survival": ((), np.float64), "power_w": ((), np.float64), "found": ((), np.int64)}
"""Per-cell metadata the archives keep beside solution, objective and measures."""


def survival_of(metrics: dict) -> float:
    """Fraction of the rollouts it stood on: 1 - fall_rate over K variants (robust), else
    0 or 1; 0 where the physics broke."""
    if metrics.get("unstable"):
        return 0.0
    if "fall_rate" in metrics:
        return 1.0 - float(metrics["fall_rate"])
    return 0.0 if metrics.get("fell") else 1.0


def power_of(metrics: dict) -> float:
    """Mean mechanical power of the servos in W: energy over the time walked (inf if
    unknown)."""
    energy = metrics.get("energy_j")
    walked = metrics.get("time_to_fall_s") if metrics.get("fell") else metrics.get("sim_time_s")
    if energy is None or not walked:
        return math.inf
    return float(energy) / float(walked)


def results_of(metrics: Sequence[dict], rep: Any) -> np.ndarray:
    """(n, 3 + D) what the archive is told of each evaluated member: objective, survival,
    power in W, then its D descriptors (``rep.descriptors``; 0 where one is missing, and
    such a member fails its cell).

    Args:
      metrics: each member's metrics (merged over its K variants in a robust run).
      rep: the ``[search.repertoire]`` settings.
    """
    out = np.zeros((len(metrics), 3 + len(rep.descriptors)))
    for i, m in enumerate(metrics):
        values = [m.get(METRIC_KEYS[d]) for d in rep.descriptors]
        known = all(v is not None and math.isfinite(v) for v in values)
        survival, power = survival_of(m), power_of(m)
        ok = known and survival >= rep.min_survival and survival > 0 and math.isfinite(power)
        objective = survival / (1.0 + power / rep.power_scale_w) if ok else FAILED
        descriptors = [float(v) if v is not None and math.isfinite(v) else 0.0 for v in values]
        power_w = power if math.isfinite(power) else 0.0
        out[i] = [objective, survival, power_w, *descriptors]
    return out


class Repertoire:
    """A QD strategy in the init / ask / tell seam (``search.strategy = "repertoire"``)."""

    name = "repertoire"
    state_class = QDState
    lo, hi = 0.0, GENE_HI

    def __init__(self, cfg: Any):
        """Args: cfg: the search settings (a ``SearchConfig``)."""
        self.cfg = cfg
        self.rep = cfg.repertoire
        self.dims = tuple(int(c) for c in self.rep.cells)
        self._problem: Any = None
        self._live: tuple | None = None  # (key of the told history, archive, result, scheduler)

    # ------------------------------------------------------------ pyribs
    def _build(self, seed: int, x0: np.ndarray, initial: np.ndarray, first: np.ndarray):
        """(archive, result archive, scheduler) of a stage: archives seeded with ``seed``,
        generation 0 (``initial`` told ``first``) added, emitters started at ``x0``."""
        from ribs.archives import GridArchive
        from ribs.emitters import EvolutionStrategyEmitter, GaussianEmitter
        from ribs.schedulers import Scheduler

        n = initial.shape[1]
        grid = {"solution_dim": n, "dims": self.dims, "ranges": self.rep.ranges()}
        cma_mae = self.rep.algorithm == "cma_mae"
        # The search's archive: thresholds start at 0 (a failed gait never enters) and
        # move at alpha (CMA-MAE) or to the entering objective (alpha 1: MAP-Elites, one
        # gait at a time). The result, each cell's best that stood, is a plain archive
        # told only the gaits that stood: a soft threshold could let a worse gait replace
        # a better one in it.
        rate = self.rep.learning_rate if cma_mae else 1.0
        archive = GridArchive(
            **grid, learning_rate=rate, threshold_min=THRESHOLD_MIN, extra_fields=FIELDS,
            seed=seed,
        )  # fmt: skip
        result = GridArchive(**grid, extra_fields=FIELDS, seed=seed + 1)
        archive.add(initial / GENE_HI, first[:, 0], first[:, 3:], **self._fields(first, 0))
        self._keep(result, initial / GENE_HI, first, 0)
        p, e_count = len(initial), len(x0)
        batches = [p // e_count + (e < p % e_count) for e in range(e_count)]
        if min(batches) < (2 if cma_mae else 1):  # pyribs' CMA-ES needs 2 to update
            raise ValueError(f"{e_count} emitters cannot share {p} genomes a generation")
        emitters = []
        # No bounds for pyribs: its CMA-ES resamples until every gene is inside them, which
        # never ends for a seed on a bound (a harmonic of amplitude 0); genomes are clipped
        # to [0, 1] x 1023 instead (``_genomes``), as the decoder clips them anyway.
        for e, start in enumerate(x0 / GENE_HI):
            kw = {"batch_size": batches[e], "seed": seed + 2 + e}
            if cma_mae:
                emitter = EvolutionStrategyEmitter(
                    archive, x0=start, sigma0=self.rep.sigma0, ranker="imp",
                    selection_rule="mu", restart_rule="basic", **kw,
                )  # fmt: skip
            else:
                emitter = GaussianEmitter(archive, sigma=self.rep.sigma0, x0=start, **kw)
            emitters.append(emitter)
        scheduler = Scheduler(archive, emitters, add_mode="batch" if cma_mae else "single")
        return archive, result, scheduler

    @staticmethod
    def _fields(told: np.ndarray, generation: int) -> dict:
        return {
            "survival": told[:, 1],
            "power_w": told[:, 2],
            "found": np.full(len(told), generation, dtype=np.int64),
        }

    def _keep(self, result, xs: np.ndarray, told: np.ndarray, generation: int) -> None:
        """Add the gaits that stood (objective > 0) to the result archive."""
        stood = told[:, 0] > THRESHOLD_MIN
        if stood.any():
            fields = {k: v[stood] for k, v in self._fields(told, generation).items()}
            result.add(xs[stood], told[stood, 0], told[stood, 3:], **fields)

    def _tell(self, scheduler, result, genomes: np.ndarray, told: np.ndarray, g: int) -> None:
        """Tell the scheduler generation ``g``; its gaits that stood join the result, as
        the genomes evaluated (clipped)."""
        scheduler.tell(told[:, 0], told[:, 3:], **self._fields(told, g))
        self._keep(result, genomes.reshape(len(genomes), -1) / GENE_HI, told, g)

    def replay(self, state: QDState, asked: bool = False):
        """(archive, result archive, scheduler) rebuilt from ``state``'s told history.

        A told state's population is the batch asked before its last tell; an ``asked``
        one's is the batch asked after it (the scheduler has then asked it). Raises
        ValueError when the replay does not ask ``state.population`` again.
        """
        history = state.history
        if not len(history):
            raise ValueError("repertoire state told nothing yet")
        archive, result, scheduler = self._build(state.seed, state.x0, state.initial, history[0])
        shape = state.population.shape[1:]
        last = state.initial.reshape(len(state.initial), *shape)
        for g in range(1, len(history)):
            last = self._genomes(scheduler.ask(), shape)
            self._tell(scheduler, result, last, history[g], g)
        if asked:
            last = self._genomes(scheduler.ask(), shape)
        if not np.array_equal(last, state.population):
            raise ValueError("repertoire state does not replay to its population")
        return archive, result, scheduler

    @staticmethod
    def _genomes(xs: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        """Solutions (n, N) in [0, 1] (unbounded: clipped here) as (n, *shape) genomes."""
        genes = np.clip(np.asarray(xs, dtype=np.float64), 0.0, 1.0) * GENE_HI
        return genes.reshape(len(genes), *shape)

    # ------------------------------------------------------------ the seam
    def use_problem(self, problem: Any) -> None:
        """The run's problem, which encodes the ``seeds`` (called before generation 0)."""
        self._problem = problem

    def seed_genomes(self, base: np.ndarray) -> np.ndarray:
        """(S, 1, N): the start gait's genome ``base`` and each of ``seeds``, encoded.

        Raises ConfigError (one line naming ``search.repertoire.seeds``) for a seed that
        cannot be read, is for a robot whose servos differ, or drives servos the genome
        does not."""
        out = [np.asarray(base, dtype=np.float64)]  # (1, N) oscillator, (M, T) matrix
        if self.rep.seeds:
            if self._problem is None:
                raise ValueError("repertoire seeds need the run's problem (use_problem)")
            out += [self._seed_genome(name, out[0].shape) for name in self.rep.seeds]
        return np.stack(out)

    def _seed_genome(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """One seed gait, read and encoded in the run's genome of ``shape``."""
        from dataclasses import replace

        from evogait.evolve.config import ConfigError
        from evogait.gait import GaitFileError, load_gait

        key = "search.repertoire.seeds"
        try:
            gait = load_gait(name)
        except GaitFileError as exc:
            raise ConfigError(f"{key}: {exc}") from None
        template = self._problem.template
        if gait.robot != template.robot:
            if not gait.spec.shares_servos(template.spec):
                raise ConfigError(
                    f"{key}: {name}: a gait for {gait.robot}, whose servos differ from "
                    f"{template.robot}'s"
                )
            gait = replace(gait, robot=template.robot)
        extra = sorted(set(gait.motor_ids) - set(template.motor_ids))
        if extra:
            raise ConfigError(
                f"{key}: {name} drives servo(s) {extra} that the genome does not "
                f"(it drives {sorted(template.motor_ids)}: the start gait's servos and "
                "search.oscillator.drive)"
            )
        try:
            genome = np.asarray(self._problem.encode(gait), dtype=np.float64)
        except ValueError as exc:
            raise ConfigError(f"{key}: {name}: {exc}") from None
        if genome.shape != shape:
            raise ConfigError(
                f"{key}: {name}: its genome has shape {genome.shape}, the run's {shape}"
            )
        return genome

    def initial_population(self, rng: np.random.Generator, base: np.ndarray) -> np.ndarray:
        """Generation 0: the S seed genomes (``seed_genomes``), then perturbations of them
        in turn (Gaussian, ``sigma0`` of the gene range), P in all."""
        seeds = self.seed_genomes(base)
        p, s = self.cfg.population_size, len(seeds)
        pop = np.stack([seeds[i % s] for i in range(p)])
        noise = rng.normal(0.0, self.rep.sigma0 * GENE_HI, size=pop[s:].shape)
        pop[s:] = np.clip(pop[s:] + noise, 0.0, GENE_HI)
        return pop

    def init(self, population: np.ndarray, fitness: np.ndarray | None = None) -> QDState:
        """A stage's state: generation 0 is ``population``; emitter e starts at row e mod S
        (the S seeds lead a run's first generation) or, given the previous stage's
        ``fitness``, at its e-th best member."""
        population = np.asarray(population, dtype=np.float64)
        p = len(population)
        flat = population.reshape(p, -1)  # pyribs' solutions are flat
        n = flat.shape[1]
        e_count = self.rep.num_emitters
        if fitness is None:
            s = min(p, 1 + len(self.rep.seeds))
            rows = [e % s for e in range(e_count)]
        else:
            order = np.argsort(-np.where(np.isfinite(fitness), fitness, -np.inf), kind="stable")
            rows = [int(order[e % p]) for e in range(e_count)]
        d = len(self.rep.descriptors)
        return QDState(
            population.copy(),
            np.full(p, np.nan),
            (None,) * p,
            seed=0,
            x0=flat[rows].copy(),
            initial=flat.copy(),
            history=np.zeros((0, p, 3 + d)),
            dims=np.array(self.dims, dtype=np.int64),
            cells=np.zeros(0, dtype=np.int64),
            elites=np.zeros((0, n)),
            objective=np.zeros(0),
            measures=np.zeros((0, d)),
            survival=np.zeros(0),
            power_w=np.zeros(0),
            found=np.zeros(0, dtype=np.int64),
        )

    def _key(self, state: QDState) -> tuple:
        return (state.seed, state.x0.tobytes(), state.initial.tobytes(), state.history.tobytes())

    def ask(self, rng: np.random.Generator, state: QDState) -> tuple[np.ndarray, QDState]:
        """The generation's genomes: generation 0 as ``init`` made it (drawing the stage's
        seed from ``rng``), then what the emitters ask; asked but not told, the same again."""
        if state.seed and state.pending.size:
            return state.population[state.pending], state
        if not state.seed:  # generation 0
            seed = int(rng.integers(1, 2**31 - 64))
            n = len(state.population)
            new = replace(state, seed=seed, fitness=np.full(n, np.nan), metrics=(None,) * n)
            return new.population, new
        if self._live is not None and self._live[0] == self._key(state):
            scheduler = self._live[3]
        else:  # a resumed run: rebuilt by replay (once)
            archive, result, scheduler = self.replay(state)
            self._live = (self._key(state), archive, result, scheduler)
        genomes = self._genomes(scheduler.ask(), state.population.shape[1:])
        n = len(genomes)
        self._live = (("asked", *self._key(state)), *self._live[1:])
        new = replace(state, population=genomes, fitness=np.full(n, np.nan), metrics=(None,) * n)
        return genomes, new

    def tell(
        self,
        genomes: np.ndarray,
        fitness: np.ndarray,
        metrics: Sequence[dict],
        state: QDState,
    ) -> QDState:
        """The state with the generation told: the archive holds whatever entered a cell.

        ``fitness`` (the run's [fitness]) is not the objective here: the objective and the
        descriptors come from ``metrics`` (``results_of``), and the state's fitness is the
        objective.
        """
        if len(genomes) != len(state.population) or len(metrics) != len(state.population):
            raise ValueError(f"told {len(metrics)} results for {len(state.population)} genomes")
        if not state.seed or len(state.pending) != len(state.population):
            raise ValueError("the repertoire is told only a whole generation it asked")
        told = results_of(metrics, self.rep)
        g = len(state.history)
        if g == 0:
            if not (told[:, 0] > THRESHOLD_MIN).any():
                # pyribs' emitters restart from an elite: an empty archive has none
                raise EmptyRepertoireError(
                    f"repertoire: none of generation 0's {len(told)} gaits (the start gait, "
                    f"the seeds and their perturbations) stays up on "
                    f"{self.rep.min_survival:.0%} of its rollouts, so no cell can be filled: "
                    "start from gaits that stand (search.init.gait, search.repertoire.seeds)"
                )
            archive, result, scheduler = self._build(state.seed, state.x0, state.initial, told)
        else:
            live = self._live
            if live is not None and live[0] == ("asked", *self._key(state)):
                _, archive, result, scheduler = live
            else:
                try:
                    archive, result, scheduler = self.replay(state, asked=True)
                except ValueError:
                    raise ValueError(
                        "the repertoire was told results of genomes it did not ask"
                    ) from None
            self._tell(scheduler, result, state.population, told, g)
        history = np.concatenate([state.history, told[None]])
        new = replace(
            state,
            fitness=told[:, 0].copy(),
            metrics=tuple(metrics),
            history=history,
            **self.archive_arrays(result),
        )
        self._live = (self._key(new), archive, result, scheduler)
        return new

    @staticmethod
    def archive_arrays(result) -> dict:
        """The filled cells of a pyribs archive as QDState's arrays, by ascending cell."""
        data = result.data()
        order = np.argsort(data["index"], kind="stable")
        return {
            "cells": np.asarray(data["index"], dtype=np.int64)[order],
            "elites": np.clip(np.asarray(data["solution"], dtype=np.float64)[order], 0.0, 1.0)
            * GENE_HI,
            "objective": np.asarray(data["objective"], dtype=np.float64)[order],
            "measures": np.asarray(data["measures"], dtype=np.float64)[order],
            "survival": np.asarray(data["survival"], dtype=np.float64)[order],
            "power_w": np.asarray(data["power_w"], dtype=np.float64)[order],
            "found": np.asarray(data["found"], dtype=np.int64)[order],
        }

    def check_told(self, state: QDState, rows: Sequence[dict]) -> None:
        """Refuse a told state (a checkpoint's) that this repertoire did not reach.

        Its last generation's results must be those its members' metrics give, each
        generation's mean and worst objective those of its log row, and replaying the
        history must ask its population again and give its archive bit for bit.
        """
        d, p = len(self.rep.descriptors), self.cfg.population_size
        if state.x0.shape != (self.rep.num_emitters, state.initial.shape[1]):
            raise ValueError("repertoire emitter starts do not match the config's emitters")
        if state.history.shape[1:] != (p, 3 + d) or tuple(state.dims) != self.dims:
            raise ValueError("repertoire history or grid does not match [search.repertoire]")
        if not np.array_equal(results_of(state.metrics, self.rep), state.history[-1]):
            raise ValueError("repertoire results are not those its members' metrics give")
        for k, (told, row) in enumerate(zip(state.history, rows, strict=False)):
            obj = told[:, 0]
            if row.get("mean_fitness") != float(obj.mean()) or row.get("worst_fitness") != float(
                obj.min()
            ):
                raise ValueError(f"repertoire history of generation {k} is not the one logged")
        archive, result, scheduler = self.replay(state)
        for key, value in self.archive_arrays(result).items():
            if not np.array_equal(getattr(state, key), value):
                raise ValueError(f"repertoire archive {key} is not the one its history gives")
        self._live = (self._key(state), archive, result, scheduler)  # resume asks from it

    def diversity(self, state: QDState) -> float:
        """Mean over genes of the batch's standard deviation, in gene units."""
        return diversity(state.population)


__all__ = [
    "EmptyRepertoireError",
    "FAILED",
    "METRIC_KEYS",
    "Repertoire",
    "power_of",
    "results_of",
    "survival_of",
]
