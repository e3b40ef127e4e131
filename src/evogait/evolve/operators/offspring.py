"""One offspring of the thesis' GA: crossover, mutation, cycle closure, then clipping."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from evogait.evolve.operators.checks import FloatArray
from evogait.evolve.operators.closure import clip_genome, cycle_closure
from evogait.evolve.operators.crossover import crossover
from evogait.evolve.operators.mutation import DEFAULT_NEIGHBOUR_FRACTION, mutate


def make_child(
    rng: np.random.Generator,
    main: ArrayLike,
    second: ArrayLike,
    *,
    crossover_kind: str = "constrained",
    mutation_kind: str = "constrained",
    p_second: float = 0.5,
    min_range: float = 0.0,
    rate: float = 0.05,
    sigma: float = 0.0,
    neighbour_fraction: float = DEFAULT_NEIGHBOUR_FRACTION,
    min_step: float = 0.0,
    closure_strength: float = 0.0,
    lo: ArrayLike | None = None,
    hi: ArrayLike | None = None,
) -> FloatArray:
    """One offspring: crossover, mutation, cycle closure, then optional clipping.

    Defaults follow the thesis' final version (constrained crossover and mutation,
    5 % per-gene rate, thesis 4.4-4.5).

    Draws:
      1. those of ``crossover(rng, main, second, crossover_kind, ...)``;
      2. those of ``mutate(rng, child, mutation_kind, ...)``.
      Closure and clipping draw nothing.

    Args:
      rng: random generator.
      main: (num_motors, num_timestamps) main parent (the constrained operators'
        reference).
      second: same shape, second parent.
      crossover_kind: in ``CROSSOVERS``.
      mutation_kind: in ``MUTATIONS``.
      p_second: crossover probability of a second-parent gene.
      min_range: floor of the constrained-crossover range half-width.
      rate: per-gene mutation probability.
      sigma: step scale for "single"/"group" mutation (genome units).
      neighbour_fraction: neighbour share for "group"/"constrained" mutation.
      min_step: step floor for "constrained" mutation.
      closure_strength: ``cycle_closure`` strength in [0, 1] (0: none).
      lo: optional scalar or (num_motors,) lower bound; given with ``hi``.
      hi: optional scalar or (num_motors,) upper bound.

    Returns:
      (num_motors, num_timestamps) child.
    """
    if (lo is None) != (hi is None):
        raise ValueError("give both lo and hi, or neither")
    child = crossover(rng, main, second, crossover_kind, p_second, min_range)
    child = mutate(rng, child, mutation_kind, rate, sigma, neighbour_fraction, min_step)
    child = cycle_closure(child, closure_strength)
    if lo is not None and hi is not None:
        child = clip_genome(child, lo, hi)
    return child
