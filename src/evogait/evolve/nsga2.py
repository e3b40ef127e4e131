"""NSGA-II (Deb et al. 2002) as a strategy: init / ask / tell over a frozen ``NSGAState``.

Elitist (mu + lambda): each generation makes P children from the P parents, and the P
survivors of the 2P are chosen by non-dominated rank, then by crowding distance within
the front that does not fit whole (largest first). Parents are picked by binary
tournaments on (rank, crowding): the lower rank wins, then the larger crowding, then
the one drawn first. The objectives are ``[search.nsga2] objectives``
(``evolve.objectives``: each has a fixed direction; a non-finite or unstable
individual is worst in all of them). Falls are a constraint by default
(``[search.nsga2] falls = "constraint"``, Deb's constrained domination): a gait that
fell ranks behind every gait that did not, by its fall share then how late it fell.
Without it, an objective measured up to the fall (heading, energy, ABS) rewards falling
at once: a gait that falls at t = 0 has 0 J and no heading change, and sits on the front.

pymoo does the sorting: ``NonDominatedSorting`` (moocore's Pareto ranks) and its
crowding distance ('cd'); neither draws random numbers. Its ``RankAndCrowding``
survival is not used, since it breaks crowding ties with a random permutation of its
own; here ties go to the lower index (parents before children), so survival draws
nothing. Variation draws only from the ``rng`` the runner passes: 'thesis' uses the
thesis' crossover and mutation (``operators.make_child`` with the ``[search]``
settings, the better parent as the main one); 'sbx' pymoo's ``cross_sbx`` and
``mut_pm``, to which that generator is handed as ``random_state`` (pymoo >= 0.6.2; older
versions drew from numpy's global state). Numpy's global state is never used, so a run
is a function of its seed and a checkpoint restores it exactly (no replay).

The runner's scalar fitness (``fitness.fitness_of``) is still each member's
``fitness``: it drives the log and ``best.json`` (the fittest survivor, as
``GAState.best_index``), not the selection. ``[search] num_elites``, ``selection`` and
``tournament_size`` are the thesis GA's and are not used here.

Example:
  >>> import numpy as np
  >>> from evogait.evolve.config import parse_config
  >>> strategy = NSGA2(parse_config({"strategy": "nsga2", "population_size": 4}).search)
  >>> base = np.full((3, 4), 512.0)
  >>> state = strategy.init(strategy.initial_population(np.random.default_rng(0), base))
  >>> genomes, state = strategy.ask(np.random.default_rng(1), state)
  >>> m = [{"dx_m": d, "heading_change_deg": 5.0, "fall_penalty_m": 0.0} for d in range(4)]
  >>> state = strategy.tell(genomes, np.zeros(4), m, state)
  >>> state.rank.tolist()  # dx 3 m dominates the others
  [3, 2, 1, 0]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from evogait.errors import InputError
from evogait.evolve import objectives as obj
from evogait.evolve.ga import TICK_HI, TICK_LO, child_of, diversity, initial_population
from evogait.evolve.state import NSGAState

FRONT_FORMAT = "evogait-front"
"""``format`` of a front document (``front_document``)."""
FRONT_VERSION = 1


def rank_and_crowding(
    f: np.ndarray, violation: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Non-dominated rank and crowding distance of each row of ``f`` (all minimised).

    With ``violation``, constrained domination (Deb et al. 2002, sec. VI): members
    without a violation are ranked among themselves as usual; every member with one
    ranks behind all of them, by its violation alone (rows compared in order, equal
    rows share a rank), with crowding 0.

    Args:
      f: (N, n_obj) finite objective values, smaller is better in every column.
      violation: optional (N, k) rows, all 0 for a feasible member, smaller better.

    Returns:
      (rank (N,) int64, 0 = the first front; crowding (N,) float64 within its front,
      inf at a front's extremes and for fronts of at most 2 members).
    """
    from pymoo.operators.survival.rank_and_crowding.metrics import get_crowding_function
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    F = np.asarray(f, dtype=np.float64)  # pymoo's name for objective values
    rank = np.zeros(len(F), dtype=np.int64)
    crowding = np.zeros(len(F))
    v = np.zeros((len(F), 1)) if violation is None else np.asarray(violation, dtype=np.float64)
    feasible = np.flatnonzero((v == 0).all(axis=1))
    infeasible = np.flatnonzero(~(v == 0).all(axis=1))
    cd = get_crowding_function("cd")
    num_fronts = 0
    if feasible.size:
        for k, front in enumerate(NonDominatedSorting().do(F[feasible])):
            rank[feasible[front]] = k
            crowding[feasible[front]] = cd.do(F[feasible[front]])
            num_fronts = k + 1
    if infeasible.size:
        rows = v[infeasible]
        _, dense = np.unique(rows, axis=0, return_inverse=True)  # lexicographic order
        rank[infeasible] = num_fronts + dense.ravel()
    return rank, crowding


def survivors(f: np.ndarray, n: int, violation: np.ndarray | None = None) -> np.ndarray:
    """Indices of the ``n`` rows of ``f`` NSGA-II keeps, in increasing order.

    Whole fronts in rank order while they fit; of the front that does not, the members
    of largest crowding distance (within that front), ties to the lower index.

    Args:
      f: (N, n_obj) finite values, all minimised.
      n: how many to keep (all N if n >= N).
      violation: optional constraint violations (``rank_and_crowding``).
    """
    rank, crowding = rank_and_crowding(f, violation)
    # lexsort: last key first; -crowding so larger is earlier; index breaks ties.
    order = np.lexsort((np.arange(len(f)), -crowding, rank))
    return np.sort(order[:n])


def better(rank: np.ndarray, crowding: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether ``b`` beats ``a`` in a tournament: lower rank, then larger crowding.

    Ties go to ``a`` (False).
    """
    ra, rb = rank[a], rank[b]
    return (rb < ra) | ((rb == ra) & (crowding[b] > crowding[a]))


def binary_tournaments(
    rng: np.random.Generator, rank: np.ndarray, crowding: np.ndarray, num: int
) -> np.ndarray:
    """Winners of ``num`` binary tournaments, each between two distinct members.

    Draws: ``rng.integers(0, N, num)`` then ``rng.integers(1, N, num)`` (the second
    contestant is the first shifted by that, mod N).

    Returns:
      (num,) indices into the population.
    """
    n = len(rank)
    a = rng.integers(0, n, num)
    b = (a + rng.integers(1, n, num)) % n if n > 1 else a
    return np.where(better(rank, crowding, a, b), b, a)


class NSGA2:
    """NSGA-II in the init / ask / tell seam of ThesisGA and CMAES (see the module)."""

    name = "nsga2"
    state_class = NSGAState

    def __init__(self, cfg: Any, lo: float = TICK_LO, hi: float = TICK_HI):
        """Args: cfg: the search settings (a ``SearchConfig``); lo, hi: gene bounds."""
        self.cfg = cfg
        self.names = tuple(cfg.nsga2.objectives)
        self.lo, self.hi = lo, hi

    def initial_population(self, rng: np.random.Generator, base: np.ndarray) -> np.ndarray:
        """Generation 0 around ``base``, as the thesis GA makes it (``ga.initial_population``)."""
        return initial_population(rng, self.cfg, base, self.lo, self.hi)

    def _fresh(self, population: np.ndarray) -> NSGAState:
        n = len(population)
        return NSGAState(
            np.asarray(population, dtype=np.float64),
            np.full(n, np.nan),
            (None,) * n,
            objectives=np.full((n, len(self.names)), np.nan),
            rank=np.full(n, -1, dtype=np.int64),
            crowding=np.full(n, np.nan),
        )

    def init(self, population: np.ndarray, fitness: np.ndarray | None = None) -> NSGAState:
        """A stage's state: ``population``, none of it evaluated yet (a new stage's robot
        changes every objective, so ``fitness`` of the last stage is not used)."""
        return self._fresh(population)

    def ask(self, rng: np.random.Generator, state: NSGAState) -> tuple[np.ndarray, NSGAState]:
        """Genomes to evaluate and the state holding parents and children.

        A state with members still to evaluate asks those (no draws). Otherwise: P
        children of the told parents, and a state of the P parents then the P children.
        Draws: ``binary_tournaments`` (2P), then the variation's, child by child for
        'thesis' (``ops.make_child``), or SBX then polynomial mutation for 'sbx'.
        """
        pending = state.pending
        if pending.size:
            return state.population[pending], state
        p = self.cfg.population_size
        winners = binary_tournaments(rng, state.rank, state.crowding, 2 * p)
        if self.cfg.nsga2.variation == "sbx":
            children = self._sbx(rng, state.population, winners, p)
        else:
            children = self._thesis(rng, state, winners, p)
        kids = self._fresh(children)
        new = NSGAState(
            np.concatenate([state.population, kids.population]),
            np.concatenate([state.fitness, kids.fitness]),
            state.metrics + kids.metrics,
            objectives=np.concatenate([state.objectives, kids.objectives]),
            rank=np.concatenate([state.rank, kids.rank]),
            crowding=np.concatenate([state.crowding, kids.crowding]),
        )
        return children, new

    def _thesis(self, rng, state: NSGAState, winners: np.ndarray, p: int) -> np.ndarray:
        cfg = self.cfg
        out = []
        for a, b in winners.reshape(p, 2):
            # The better parent is the main one of the constrained operators.
            swap = better(state.rank, state.crowding, np.array([a]), np.array([b]))[0]
            main, second = (b, a) if swap else (a, b)
            out.append(
                child_of(
                    rng, state.population[main], state.population[second], cfg, self.lo, self.hi
                )
            )
        return np.stack(out)

    def _sbx(self, rng, population: np.ndarray, winners: np.ndarray, p: int) -> np.ndarray:
        from pymoo.operators.crossover.sbx import cross_sbx
        from pymoo.operators.mutation.pm import mut_pm

        shape = population.shape[1:]
        flat = population.reshape(len(population), -1)
        num_matings = (p + 1) // 2
        n_var = flat.shape[1]
        xl, xu = np.full(n_var, self.lo), np.full(n_var, self.hi)
        # (2, matings, n_var): the first and second parent of each mating.
        X = flat[winners[: 2 * num_matings]].reshape(num_matings, 2, n_var).transpose(1, 0, 2)
        col = np.ones((num_matings, 1))
        Q = cross_sbx(
            X, xl, xu, self.cfg.nsga2.sbx_eta * col, 0.5 * col, 0.5 * col, random_state=rng
        )
        kids = Q.transpose(1, 0, 2).reshape(2 * num_matings, n_var)[:p]
        kids = mut_pm(
            kids,
            xl,
            xu,
            np.full(p, self.cfg.nsga2.pm_eta),
            np.full(p, self.cfg.mutation_rate),
            at_least_once=False,
            random_state=rng,
        )
        return np.clip(kids, self.lo, self.hi).reshape(p, *shape)

    def tell(
        self,
        genomes: np.ndarray,
        fitness: np.ndarray,
        metrics: Sequence[dict],
        state: NSGAState,
    ) -> NSGAState:
        """The P survivors once the asked members' results are in, with their objective
        values, and rank and crowding recomputed among the survivors (falls as a
        constraint unless ``falls`` is 'objective')."""
        if len(genomes) != len(state.pending):
            raise ValueError(f"told {len(fitness)} results for {len(state.pending)} asked genomes")
        filled = state.told(fitness, metrics)
        fit, told = filled.fitness, list(filled.metrics)
        natural = obj.values(self.names, told, fit)
        minimised = obj.minimised(self.names, natural)
        v = obj.violations(told, fit) if self.cfg.nsga2.falls == "constraint" else None
        keep = survivors(minimised, self.cfg.population_size, v)
        rank, crowding = rank_and_crowding(minimised[keep], None if v is None else v[keep])
        return NSGAState(
            state.population[keep],
            fit[keep],
            tuple(told[i] for i in keep),
            objectives=natural[keep],
            rank=rank,
            crowding=crowding,
        )

    def diversity(self, state: NSGAState) -> float:
        """Mean over genes of the population's standard deviation, in ticks."""
        return diversity(state.population)

    def check_told(self, state: NSGAState, rows: Sequence[dict] = ()) -> None:
        """Refuse a told state (a checkpoint's) whose objectives, ranks or crowding
        distances are not what ``tell`` makes of its members' metrics and fitness.

        Raises ValueError naming which; KeyError or TypeError for metrics that are not
        an evaluation's."""
        natural = obj.values(self.names, state.metrics, state.fitness)
        if not np.array_equal(natural, state.objectives, equal_nan=True):
            raise ValueError("NSGA-II objectives are not those of its members' metrics")
        v = None
        if self.cfg.nsga2.falls == "constraint":
            v = obj.violations(state.metrics, state.fitness)
        rank, crowding = rank_and_crowding(obj.minimised(self.names, natural), v)
        if not (np.array_equal(rank, state.rank) and np.array_equal(crowding, state.crowding)):
            raise ValueError("NSGA-II ranks or crowding distances are not those of its objectives")

    def front(self, state: NSGAState) -> np.ndarray:
        """Indices of the first front's usable members, best in the first objective first.

        A member is usable when it has a finite fitness and stable physics (every row
        of an unusable one is NaN); ties keep the population order.
        """
        first = np.flatnonzero((state.rank == 0) & ~np.isnan(state.objectives).all(axis=1))
        key = obj.minimised(self.names, state.objectives[first])[:, 0]
        return first[np.argsort(key, kind="stable")]

    def front_document(
        self, cfg: Any, problem: Any, state: NSGAState, stage: int, generation: int
    ) -> dict[str, Any]:
        """``front_document`` of ``state``: the hook a runner calls at a stage's end."""
        return front_document(cfg, problem, state, stage, generation)


def front_document(
    cfg: Any, problem: Any, state: NSGAState, stage: int, generation: int
) -> dict[str, Any]:
    """The first front of ``state`` as JSON data: each member's objectives, metrics and gait.

    Args:
      cfg: the run's config (a ``RunConfig``, strategy 'nsga2').
      problem: the run's problem (``problem.make_run_problem``): decodes genomes to gaits.
      state: a told NSGA-II state (a checkpoint's).
      stage, generation: 0-based stage and its generation the state is of.

    Returns:
      {'format', 'version', 'run', 'seed', 'stage' (1-based), 'mass_kg', 'generation',
      'objectives' (``objectives.describe``), 'members': [{'member' (1-based, the
      number ``evogait front --export`` takes), 'index' (in the population),
      'objectives' {name: value or None}, 'fitness', 'crowding', 'metrics', 'gait' (a
      gait document, ``gait_to_dict``)}]}.
    """
    from evogait.gait import gait_to_dict

    strategy = NSGA2(cfg.search)
    names = strategy.names
    members = []
    for k, i in enumerate(strategy.front(state), start=1):
        values = {
            n: (None if np.isnan(v) else float(v))
            for n, v in zip(names, state.objectives[i], strict=True)
        }
        fit = float(state.fitness[i])
        meta = {
            "run": cfg.name,
            "seed": cfg.seed,
            "stage": stage + 1,
            "mass_kg": cfg.stages[stage].mass_kg,
            "generation": generation,
            "front_member": k,
            "objectives": values,
            "metrics": state.metrics[i],
        }
        gait = problem.decode(state.population[i])
        members.append(
            {
                "member": k,
                "index": int(i),
                "objectives": values,
                "fitness": fit if np.isfinite(fit) else None,
                "crowding": float(state.crowding[i]) if np.isfinite(state.crowding[i]) else None,
                "metrics": state.metrics[i],
                "gait": gait_to_dict(gait, name=f"{cfg.name}_stage{stage + 1}_front{k}", meta=meta),
            }
        )
    return {
        "format": FRONT_FORMAT,
        "version": FRONT_VERSION,
        "run": cfg.name,
        "seed": cfg.seed,
        "stage": stage + 1,
        "mass_kg": cfg.stages[stage].mass_kg,
        "generation": generation,
        "objectives": obj.describe(names),
        "members": members,
    }


class FrontError(InputError, ValueError):
    """A run directory whose Pareto front cannot be read; the message is one line."""


def load_front(
    run_dir: str | Path,
    *,
    allow_pickle: bool = False,
    warn_fn: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The first front of an NSGA-II run's newest intact checkpoint (``front_document``).

    Works on finished, running and crashed runs alike: the checkpoint holds every
    survivor's genome, metrics and objective values, so nothing is simulated.

    Args:
      run_dir: a run directory of strategy 'nsga2'.
      allow_pickle: also read a legacy pickle checkpoint (trusted run directories only).
      warn_fn: told of each damaged newer checkpoint passed over (``newest_checked``).

    Returns:
      ``front_document`` plus 'checkpoint' (its file name) and 'population':
      {'objectives': (P, n_obj) natural values as lists (None: missing), 'rank': (P,)},
      the whole last generation. Raises FrontError (one line) for a missing directory,
      a run of another strategy, or a run without an NSGA-II checkpoint yet.
    """
    from evogait.evolve.problem import make_run_problem
    from evogait.evolve.restore import newest_checked

    cfg, template, path, data, state = newest_checked(
        run_dir, NSGA2.name, "Pareto front", FrontError, allow_pickle, warn_fn
    )
    if int(data["stage"]) >= len(cfg.stages) or len(state.objectives[0]) != len(
        cfg.search.nsga2.objectives
    ):
        raise FrontError(f"{path}: does not belong to this run")
    problem = make_run_problem(cfg, template)
    doc = front_document(cfg, problem, state, int(data["stage"]), int(data["generation"]))
    doc["checkpoint"] = path.name
    doc["population"] = {
        "objectives": [[None if np.isnan(v) else float(v) for v in r] for r in state.objectives],
        "rank": state.rank.tolist(),
    }
    return doc


__all__ = [
    "FRONT_FORMAT",
    "NSGA2",
    "FrontError",
    "load_front",
    "NSGAState",
    "better",
    "binary_tournaments",
    "front_document",
    "rank_and_crowding",
    "survivors",
]
