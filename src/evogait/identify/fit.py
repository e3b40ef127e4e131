"""Fit servo and body parameters to recordings with CMA-ES (pycma).

The objective is ``replay.replay_error`` over every segment of every recording (one
RMS in ticks), a deterministic function of the candidate. CMA-ES searches the unit
cube of ``space.Space`` (bounded, each parameter's box mapped linearly), starting at
the nominal values with step 0.3; restart r uses the seed ``1000 * seed + r + 1``
(pycma treats 0 as "from the clock") and, from the second restart on, starts at a
uniform draw of ``default_rng([seed, r])`` in the cube. The result is the best of all
restarts; the spread of each parameter is the range of the restart bests.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from evogait.errors import InputError, SetupError
from evogait.hardware.recording import Recording
from evogait.identify.replay import Segment, replay_error, segments
from evogait.identify.space import Space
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


def nominal_robot(recordings: Sequence[Recording]) -> RobotParams:
    """The recordings' robot at the recorded mass (one robot and mass for all)."""
    robots = {r.robot for r in recordings}
    masses = {r.mass_kg for r in recordings if r.mass_kg is not None}
    if len(robots) != 1 or len(masses) > 1:
        raise InputError("recordings: all must be of one robot at one mass")
    kw = {"mass_kg": masses.pop()} if masses else {}
    return RobotParams(name=robots.pop(), **kw)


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
      seed: root of the restarts' seeds (module docstring).
      restarts: CMA-ES runs (>= 1).
      max_evals: evaluations per restart (pycma ``maxfevals``), each one replay of all
        recordings.
      nominal: the robot to start from; None = ``nominal_robot(recordings)``.
      progress_fn: called with one line per CMA-ES generation.
    """
    try:
        import cma
    except ImportError:
        raise SetupError("identify needs pycma: pip install 'cma>=3.3,<5'") from None
    if restarts < 1 or max_evals < 1:
        raise InputError("`restarts` and `max_evals` must be >= 1")
    if not recordings:
        raise InputError("identify needs at least one recording")
    base = nominal or nominal_robot(recordings)
    space = Space(params, base)
    segs: list[Segment] = [s for r in recordings for s in segments(r)]
    evals = 0
    with Simulator(num_threads=1) as sim:

        def error(x: np.ndarray) -> float:
            nonlocal evals
            evals += 1
            e = replay_error(sim, segs, space.apply(space.from_unit(x)))
            return e if math.isfinite(e) else 1e6

        x_nominal = space.to_unit(space.values(base))
        error_before = error(x_nominal)
        bests: list[tuple[float, np.ndarray]] = []
        for r in range(restarts):
            x0 = x_nominal if r == 0 else np.random.default_rng([seed, r]).uniform(size=space.dim)
            opts = {
                "seed": 1000 * int(seed) + r + 1,
                "bounds": [0.0, 1.0],
                "maxfevals": max_evals,
                "verbose": -9,
                "tolfun": 1e-4,
            }
            es = cma.CMAEvolutionStrategy(list(x0), SIGMA0, opts)
            while not es.stop():
                xs = es.ask()
                es.tell(xs, [error(np.asarray(x)) for x in xs])
                if progress_fn is not None:
                    progress_fn(
                        f"restart {r + 1}/{restarts}: {es.result.evaluations} evaluations, "
                        f"best {es.result.fbest:.3f} ticks"
                    )
            bests.append((float(es.result.fbest), np.asarray(es.result.xbest, dtype=float)))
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
        error_after=min(best_err, error_before),
        params=space.apply(fitted),
        evaluations=evals,
    )


def stderr_progress(line: str) -> None:
    """Progress on stderr, one line each."""
    print(f"evogait identify: {line}", file=sys.stderr, flush=True)
