"""Initial populations (thesis 4.1): mutated copies of an existing gait, or uniform
random genomes (learning from scratch).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from evogait.evolve.operators.checks import FloatArray, as_genome, check_count, motor_bound
from evogait.evolve.operators.mutation import DEFAULT_NEIGHBOUR_FRACTION, mutate


def mutated_copies(
    rng: np.random.Generator,
    base: ArrayLike,
    population_size: int,
    kind: str,
    rate: float,
    sigma: float,
    neighbour_fraction: float = DEFAULT_NEIGHBOUR_FRACTION,
    min_step: float = 0.0,
) -> FloatArray:
    """Initial population of mutated copies of an existing gait (thesis 4.1).

    Individual 0 is the base unchanged; individuals 1..P-1 are ``mutate(rng, base,
    kind, ...)``. A higher ``rate`` than during evolution may be passed to spread the
    population; a copy can still equal the base (probability 1 - eq. 4.5).

    Draws:
      For p = 1, ..., population_size - 1 in order: the draws of ``mutate``.

    Args:
      rng: random generator.
      base: (num_motors, num_timestamps) existing gait.
      population_size: number of individuals P (>= 1).
      kind: mutation kind, in ``MUTATIONS``.
      rate: per-gene mutation probability in [0, 1].
      sigma: step scale for "single"/"group", genome units.
      neighbour_fraction: neighbour share for "group"/"constrained".
      min_step: step floor for "constrained".

    Returns:
      (population_size, num_motors, num_timestamps) population.
    """
    base = as_genome(base, "base")
    population_size = check_count(population_size, "population_size", 1, np.iinfo(np.intp).max)
    population = np.empty((population_size, *base.shape), dtype=np.float64)
    population[0] = base
    for index in range(1, population_size):
        population[index] = mutate(
            rng, base, kind, rate, sigma, neighbour_fraction=neighbour_fraction, min_step=min_step
        )
    return population


def random_population(
    rng: np.random.Generator,
    population_size: int,
    lo: ArrayLike,
    hi: ArrayLike,
    shape: tuple[int, int],
) -> FloatArray:
    """Uniform random genomes ("learning from scratch", the alternative to thesis 4.1).

    Draws:
      1. ``rng.random((population_size, *shape))`` = r; genes are lo + (hi - lo) * r.

    Args:
      rng: random generator.
      population_size: number of individuals P (>= 1).
      lo: scalar or (num_motors,) lower bound per motor.
      hi: scalar or (num_motors,) upper bound per motor, >= lo.
      shape: (num_motors, num_timestamps) of each genome.

    Returns:
      (population_size, num_motors, num_timestamps) genes in [lo, hi).
    """
    population_size = check_count(population_size, "population_size", 1, np.iinfo(np.intp).max)
    dims = tuple(int(size) for size in shape)
    if len(dims) != 2 or min(dims) < 1:
        raise ValueError(f"shape must be (num_motors, num_timestamps) >= 1, got {shape}")
    lo_b, hi_b = motor_bound(lo), motor_bound(hi)
    if np.any(lo_b > hi_b):
        raise ValueError("lo must not exceed hi")
    uniform = rng.random((population_size, *dims))
    return lo_b + (hi_b - lo_b) * uniform
