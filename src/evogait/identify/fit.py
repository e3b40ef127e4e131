"""Fit servo and body parameters to recordings: CMA-ES (pycma), or a bounded 1-D search.

The objective is ``replay.replay_error`` over every segment of every recording (one
RMS in ticks), a deterministic function of the candidate. The search runs in the unit
cube of ``space.Space`` (bounded, each parameter's box mapped linearly).

Two or more coordinates: CMA-ES, starting at the nominal values with step 0.3; restart
r uses the pycma seed ``1 + (1000 * seed + r) mod (2^32 - 1)`` (pycma takes seeds
1..2^32 - 1 and treats 0 as "from the clock"; for seeds below 4,294,967 this is
``1000 * seed + r + 1``) and, from the second restart on, starts at a uniform draw of
``default_rng([seed, r])`` in the cube.

One coordinate (``--params latency``, pycma needs two): Brent's bounded search
(``scipy.optimize.minimize_scalar(method="bounded")``) over the whole unit interval to
XATOL. Restart 0 searches the coordinate itself; restart r >= 1 searches it through the
warp x = u^g, g = 2^w with w uniform in -1..1 from ``default_rng([seed, r])``: a
monotone warp keeps one minimum one minimum but moves the search's probes, so restarts
that agree mean a well-determined parameter, as CMA-ES restarts from other starts do.

Either way every restart stops after ``max_evals`` evaluations (CMA-ES may finish its
generation), the nominal values count as restart 0's first evaluation, and the result is
the best candidate actually evaluated, with its own error: the values written replay
to exactly ``error_after``. The spread of each parameter is the range of the restart
bests.
"""

from __future__ import annotations

import contextlib
import importlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from evogait.errors import InputError, SetupError
from evogait.identify.replay import Segment, replay_error, segments
from evogait.identify.space import Space
from evogait.recording import Recording
from evogait.robot.params import RobotParams
from evogait.sim.rollout import Simulator

DEFAULT_PARAMS = ("kp", "damping", "latency", "torso_com")
SIGMA0 = 0.3
"""CMA-ES initial step in the unit cube."""


@dataclass(frozen=True)
class Fit:
    """What ``identify`` found."""

    labels: tuple[str, ...]
    """One per fitted coordinate (``space.PARAMETERS`` labels)."""
    nominal: np.ndarray
    fitted: np.ndarray
    spread_min: np.ndarray
    """Per coordinate, the smallest restart best."""
    spread_max: np.ndarray
    restart_errors: tuple[float, ...]
    error_before: float
    """RMS error in ticks with the nominal parameters."""
    error_after: float
    params: RobotParams
    """The nominal robot with the fitted values."""
    evaluations: int
    method: str = "CMA-ES"
    """The search: "CMA-ES", or "bounded Brent" for one coordinate (module docstring)."""


def nominal_robot(recordings: Sequence[Recording]) -> RobotParams:
    """The recordings' robot at the recorded mass (one robot and mass for all)."""
    robots = {r.robot for r in recordings}
    masses = {r.mass_kg for r in recordings if r.mass_kg is not None}
    if len(robots) != 1 or len(masses) > 1:
        raise InputError("recordings: all must be of one robot at one mass")
    kw = {"mass_kg": masses.pop()} if masses else {}
    return RobotParams(name=robots.pop(), **kw)


SEED_MAX = 2**63 - 1
"""Largest root seed (``cli.common.SEED``)."""
PYCMA_SEEDS = 2**32 - 1
"""pycma seeds restarts with 1..PYCMA_SEEDS (module docstring)."""
XATOL = 1e-3
"""The bounded 1-D search's tolerance, in the unit interval (a thousandth of the box)."""


def pycma_seed(seed: int, restart: int) -> int:
    """pycma's seed of ``restart`` under the root ``seed``: within 1..PYCMA_SEEDS."""
    return 1 + (1000 * int(seed) + restart) % PYCMA_SEEDS


class _BudgetSpentError(Exception):
    """A restart has spent its evaluations."""


class _Objective:
    """The replay error of unit-cube points, remembering the best point of each restart."""

    def __init__(self, error_fn: Callable[[np.ndarray], float]):
        self.error_fn = error_fn
        self.evaluations = 0
        self.budget = math.inf
        self.best: tuple[float, np.ndarray] = (math.inf, np.empty(0))

    def start(self, budget: float) -> None:
        """A new restart: its own best, at most ``budget`` evaluations."""
        self.budget = budget
        self.best = (math.inf, np.empty(0))

    def __call__(self, x: np.ndarray) -> float:
        if self.budget <= 0:
            raise _BudgetSpentError
        self.budget -= 1
        self.evaluations += 1
        x = np.clip(np.asarray(x, dtype=float).ravel(), 0.0, 1.0)
        e = self.error_fn(x)
        e = e if math.isfinite(e) else 1e6
        if e < self.best[0]:
            self.best = (e, x.copy())
        return e


def _check_seed(seed: int) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise InputError(f"`seed` must be a whole number 0..{SEED_MAX}, got {seed!r}")
    if not 0 <= seed <= SEED_MAX:
        raise InputError(f"`seed` must be 0..{SEED_MAX}, got {seed}")
    return int(seed)


def _cma_restart(
    objective: _Objective,
    x0: np.ndarray,
    seed: int,
    r: int,
    max_evals: int,
    progress: Callable[[int], None],
) -> None:
    import cma

    opts = {
        "seed": pycma_seed(seed, r),
        "bounds": [0.0, 1.0],
        "maxfevals": max_evals,
        "verbose": -9,
        "tolfun": 1e-4,
    }
    es = cma.CMAEvolutionStrategy(list(x0), SIGMA0, opts)
    while not es.stop():
        xs = es.ask()
        es.tell(xs, [objective(np.asarray(x)) for x in xs])
        progress(es.result.evaluations)


def _bounded_restart(
    objective: _Objective, seed: int, r: int, progress: Callable[[int], None]
) -> None:
    from scipy.optimize import minimize_scalar

    g = 1.0 if r == 0 else 2.0 ** np.random.default_rng([seed, r]).uniform(-1.0, 1.0)
    count = 0

    def f(u: float) -> float:
        nonlocal count
        count += 1
        e = objective(np.array([float(u) ** g]))
        if count % 10 == 0:
            progress(count)
        return e

    with contextlib.suppress(_BudgetSpentError):
        minimize_scalar(f, bounds=(0.0, 1.0), method="bounded", options={"xatol": XATOL})
    if count % 10:
        progress(count)


def identify(
    recordings: Sequence[Recording],
    params: Sequence[str] = DEFAULT_PARAMS,
    *,
    seed: int = 0,
    restarts: int = 3,
    max_evals: int = 300,
    nominal: RobotParams | None = None,
    progress_fn: Callable[[str], None] | None = None,
) -> Fit:
    """Fit ``params`` (names of ``space.PARAMETERS``) to ``recordings``.

    Args:
      recordings: step and gait recordings of one robot.
      params: what to fit; the rest stays at ``nominal``.
      seed: root of the restarts' seeds, 0..SEED_MAX (module docstring).
      restarts: CMA-ES runs, or bounded 1-D searches for one coordinate (>= 1).
      max_evals: evaluations per restart, each one replay of all recordings.
      nominal: the robot to start from; None = ``nominal_robot(recordings)``.
      progress_fn: called with one line per CMA-ES generation (every 10 evaluations of
        a 1-D search).

    Returns:
      The best candidate evaluated; ``error_after`` is its replay error.
    """
    seed = _check_seed(seed)
    if restarts < 1 or max_evals < 1:
        raise InputError("`restarts` and `max_evals` must be >= 1")
    if not recordings:
        raise InputError("identify needs at least one recording")
    base = nominal or nominal_robot(recordings)
    space = Space(params, base)
    need = "scipy>=1.11,<2" if space.dim == 1 else "cma>=3.3,<5"
    try:
        importlib.import_module("scipy.optimize" if space.dim == 1 else "cma")
    except ImportError:
        raise SetupError(f"identify needs {need.split('>')[0]}: pip install '{need}'") from None
    segs: list[Segment] = [s for r in recordings for s in segments(r)]
    bests: list[tuple[float, np.ndarray]] = []
    with Simulator(num_threads=1) as sim:
        objective = _Objective(lambda x: replay_error(sim, segs, space.apply(space.from_unit(x))))
        x_nominal = space.to_unit(space.values(base))
        for r in range(restarts):

            def progress(evals: int, r: int = r) -> None:
                if progress_fn is not None:
                    progress_fn(
                        f"restart {r + 1}/{restarts}: {evals} evaluations, "
                        f"best {objective.best[0]:.3f} ticks"
                    )

            # The nominal values are restart 0's extra evaluation; CMA-ES stops itself
            # (after the generation that reaches max_evals).
            objective.start(max_evals + (r == 0) if space.dim == 1 else math.inf)
            if r == 0:
                error_before = objective(x_nominal)
            if space.dim == 1:
                _bounded_restart(objective, seed, r, progress)
            else:
                rng = np.random.default_rng([seed, r])
                x0 = x_nominal if r == 0 else rng.uniform(size=space.dim)
                _cma_restart(objective, x0, seed, r, max_evals, progress)
            bests.append(objective.best)
    best_err, best_x = min(bests, key=lambda b: b[0])
    values = np.array([space.from_unit(x) for _, x in bests])
    fitted = space.from_unit(best_x)
    return Fit(
        labels=tuple(space.labels),
        nominal=space.values(base),
        fitted=fitted,
        spread_min=values.min(axis=0),
        spread_max=values.max(axis=0),
        restart_errors=tuple(e for e, _ in bests),
        error_before=error_before,
        error_after=best_err,
        params=space.apply(fitted),
        evaluations=objective.evaluations,
        method="bounded Brent" if space.dim == 1 else "CMA-ES",
    )
