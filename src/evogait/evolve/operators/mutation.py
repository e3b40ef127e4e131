"""Mutation of the thesis' GA (section 4.5, eq. 4.5, fig. 4.5-4.7): single-gene, group
and constrained mutation.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from evogait.evolve.operators.checks import (
    FloatArray,
    as_genome,
    check_count,
    check_non_negative,
    check_probability,
)

DEFAULT_NEIGHBOUR_FRACTION = 1.0 / 3.0  # thesis 4.5: neighbours move by k / 3


def prob_individual_mutated(rate: float, num_genes: int) -> float:
    """Probability that an individual has at least one mutated gene (thesis eq. 4.5).

    Prob(x_i is mutated) = 1 - (1 - p_m)^n, p_m the per-gene rate and n the number of
    genes (thesis: 5-10 % gives about 87-99 %).

    Args:
      rate: per-gene mutation probability p_m in [0, 1].
      num_genes: number of genes n (>= 0).

    Returns:
      The probability, in [0, 1].
    """
    rate = check_probability(rate, "rate")
    num_genes = check_count(num_genes, "num_genes", 0, np.iinfo(np.int64).max)
    return 1.0 - (1.0 - rate) ** num_genes


def _mutation_mask(rng: np.random.Generator, shape: tuple[int, ...], rate: float) -> NDArray:
    rate = check_probability(rate, "rate")
    return rng.random(shape) < rate


def _gaussian_steps(
    rng: np.random.Generator, genome: FloatArray, rate: float, sigma: float
) -> FloatArray:
    """Steps k = sigma * clip(N(0, 1), -1, 1) on mutated genes, 0 elsewhere."""
    sigma = check_non_negative(sigma, "sigma")
    mutated = _mutation_mask(rng, genome.shape, rate)
    gauss = np.clip(rng.standard_normal(genome.shape), -1.0, 1.0)
    return np.where(mutated, sigma * gauss, 0.0)


def _spread(steps: FloatArray, neighbour_fraction: float) -> FloatArray:
    """Total change per gene: its own step plus a fraction of each neighbour's step.

    Neighbours are the previous and next timestamp of the same motor (periodic). With
    T = 2 the two neighbours are the same gene, counted once; with T = 1 there is none.
    """
    neighbour_fraction = check_non_negative(neighbour_fraction, "neighbour_fraction")
    num_timestamps = steps.shape[-1]
    change = steps.copy()
    if num_timestamps >= 2:
        change += neighbour_fraction * np.roll(steps, 1, axis=-1)  # step of j-1 reaches j
    if num_timestamps >= 3:
        change += neighbour_fraction * np.roll(steps, -1, axis=-1)  # step of j+1 reaches j
    return change


def single_mutation(
    rng: np.random.Generator, genome: ArrayLike, rate: float, sigma: float
) -> FloatArray:
    """Single-gene mutation (thesis 4.5, fig. 4.5).

    Each gene is mutated with probability ``rate`` by k = sigma * g, g ~ N(0, 1)
    clipped to [-1, 1]; only that gene changes.

    Draws:
      1. ``rng.random(genome.shape)``: gene mutated where < rate;
      2. ``rng.standard_normal(genome.shape)``: g for every gene (used where mutated).

    Args:
      rng: random generator.
      genome: (num_motors, num_timestamps) parent.
      rate: per-gene mutation probability p_m in [0, 1] (thesis: 0.05-0.1).
      sigma: step scale ("the constant"), genome units, >= 0.

    Returns:
      (num_motors, num_timestamps) mutated copy.
    """
    genome = as_genome(genome)
    return genome + _gaussian_steps(rng, genome, rate, sigma)


def group_mutation(
    rng: np.random.Generator,
    genome: ArrayLike,
    rate: float,
    sigma: float,
    neighbour_fraction: float = DEFAULT_NEIGHBOUR_FRACTION,
) -> FloatArray:
    """Group mutation (thesis 4.5, fig. 4.6): the neighbours follow the mutated gene.

    A mutated gene (i, j) moves by k as in ``single_mutation``, and genes (i, j-1) and
    (i, j+1) (periodic) move by neighbour_fraction * k. Changes from mutated genes
    that touch add up.

    Draws:
      Same as ``single_mutation``: 1. ``rng.random(genome.shape)`` (< rate: mutated);
      2. ``rng.standard_normal(genome.shape)``.

    Args:
      rng: random generator.
      genome: (num_motors, num_timestamps) parent.
      rate: per-gene mutation probability in [0, 1].
      sigma: step scale, genome units, >= 0.
      neighbour_fraction: share of k applied to each neighbour (thesis: 1/3).

    Returns:
      (num_motors, num_timestamps) mutated copy.
    """
    genome = as_genome(genome)
    steps = _gaussian_steps(rng, genome, rate, sigma)
    return genome + _spread(steps, neighbour_fraction)


def constrained_mutation(
    rng: np.random.Generator,
    genome: ArrayLike,
    rate: float,
    neighbour_fraction: float = DEFAULT_NEIGHBOUR_FRACTION,
    min_step: float = 0.0,
) -> FloatArray:
    """Constrained group mutation (thesis 4.5, fig. 4.7): steps sized by the local motion.

    For a mutated gene, k = s * u * a[i, j] with a[i, j] the average change of the motor
    into and out of the timestamp, a = max((|g[i,j]-g[i,j-1]| + |g[i,j+1]-g[i,j]|) / 2,
    min_step) (periodic), u ~ U[0, 1) and s = -1 or +1 with equal probability. The
    neighbours move by neighbour_fraction * k as in ``group_mutation``. All steps are
    computed from the input genome before any is applied.

    Draws:
      1. ``rng.random(genome.shape)``: gene mutated where < rate;
      2. ``rng.random(genome.shape)``: u;
      3. ``rng.random(genome.shape)``: s = -1 where < 0.5, else +1.

    Args:
      rng: random generator.
      genome: (num_motors, num_timestamps) parent.
      rate: per-gene mutation probability in [0, 1].
      neighbour_fraction: share of k applied to each neighbour (thesis: 1/3).
      min_step: floor of the average change a (genome units), so plateaus can mutate.

    Returns:
      (num_motors, num_timestamps) mutated copy.
    """
    genome = as_genome(genome)
    min_step = check_non_negative(min_step, "min_step")
    mutated = _mutation_mask(rng, genome.shape, rate)
    fraction = rng.random(genome.shape)  # u
    sign = np.where(rng.random(genome.shape) < 0.5, -1.0, 1.0)  # s
    move_in = np.abs(genome - np.roll(genome, 1, axis=-1))
    move_out = np.abs(np.roll(genome, -1, axis=-1) - genome)
    average = np.maximum((move_in + move_out) / 2.0, min_step)  # a
    steps = np.where(mutated, sign * fraction * average, 0.0)
    return genome + _spread(steps, neighbour_fraction)


MUTATIONS: dict[str, Callable[..., FloatArray]] = {
    "single": lambda rng, g, rate, sigma, nf, min_step: single_mutation(rng, g, rate, sigma),
    "group": lambda rng, g, rate, sigma, nf, min_step: group_mutation(rng, g, rate, sigma, nf),
    "constrained": lambda rng, g, rate, sigma, nf, min_step: constrained_mutation(
        rng, g, rate, nf, min_step
    ),
}
"""Mutation kinds (thesis 4.5): name -> fn(rng, genome, rate, sigma, neighbour_fraction,
min_step) (config literal ``mutation``)."""


def mutate(
    rng: np.random.Generator,
    genome: ArrayLike,
    kind: str,
    rate: float,
    sigma: float,
    neighbour_fraction: float = DEFAULT_NEIGHBOUR_FRACTION,
    min_step: float = 0.0,
) -> FloatArray:
    """Dispatch to a mutation by name, ``kind`` in ``MUTATIONS``.

    Draws: those of the chosen operator. Unused arguments are ignored: "single" uses
    rate and sigma, "group" adds neighbour_fraction, "constrained" uses rate,
    neighbour_fraction and min_step (not sigma).

    Returns:
      (num_motors, num_timestamps) mutated copy.
    """
    if kind not in MUTATIONS:
        raise ValueError(f"unknown mutation {kind!r}; expected one of {tuple(MUTATIONS)}")
    return MUTATIONS[kind](rng, genome, rate, sigma, neighbour_fraction, min_step)
