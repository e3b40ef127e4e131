"""Selection of the thesis' GA (section 4.3): elites, tournaments, group winners.

Fitness is a (population_size,) float array, larger is better. ``-inf`` marks a failed
evaluation and ``nan`` is treated as ``-inf``; neither ever beats a finite value. Ties
are broken deterministically by the lower population index. Each random operator
documents its exact draw order ("Draws:").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from evogait.evolve.operators.checks import FloatArray, IntArray, as_fitness, check_count

SELECTIONS = ("tournament", "group_winners")
"""Selection schemes of the GA: 'tournament' (final thesis version), 'group_winners'
(iteration 1); ``ga.ThesisGA`` dispatches on them."""


def _best_of(key: FloatArray, indices: ArrayLike) -> int:
    """Index (from ``indices``) of the largest key; ties go to the lowest index."""
    indices = np.asarray(indices, dtype=np.intp)
    values = key[indices]
    return int(indices[values == values.max()].min())


def elite_indices(fitness: ArrayLike, num_elites: int) -> IntArray:
    """The ``num_elites`` fittest individuals, best first (thesis 4.3: top 10 kept).

    Args:
      fitness: (population_size,) fitness, larger is better; -inf/nan rank last.
      num_elites: how many to keep, 0 <= num_elites <= population_size.

    Returns:
      (num_elites,) int population indices, best first; ties by lower index.
    """
    key = as_fitness(fitness)
    num_elites = check_count(num_elites, "num_elites", 0, key.size)
    # Stable sort of -key: equal fitness keeps the lower index first.
    return np.argsort(-key, kind="stable")[:num_elites].astype(np.intp)


def tournament(rng: np.random.Generator, fitness: ArrayLike, tournament_size: int) -> int:
    """Tournament selection: the fittest of a random group (thesis 4.3, final version).

    Draws:
      1. ``rng.choice(population_size, size=tournament_size, replace=False)``: the group
         of distinct individuals.

    Args:
      rng: random generator.
      fitness: (population_size,) fitness, larger is better.
      tournament_size: group size, 1 <= tournament_size <= population_size (thesis: 10).

    Returns:
      Population index of the group's fittest member (ties: lower index); a -inf
      member only wins when the whole group is -inf.
    """
    key = as_fitness(fitness)
    tournament_size = check_count(tournament_size, "tournament_size", 1, key.size)
    group = rng.choice(key.size, size=tournament_size, replace=False)
    return _best_of(key, group)


def tournament_pairs(
    rng: np.random.Generator, fitness: ArrayLike, tournament_size: int, num_pairs: int
) -> IntArray:
    """Parents for ``num_pairs`` children, each parent the winner of its own tournament.

    Draws:
      For each pair in order: ``tournament`` for the main parent (column 0), then
      ``tournament`` for the second parent (column 1). The two may coincide.

    Args:
      rng: random generator.
      fitness: (population_size,) fitness, larger is better.
      tournament_size: group size of each tournament.
      num_pairs: number of children to breed (>= 0).

    Returns:
      (num_pairs, 2) int population indices ``[main, second]``.
    """
    num_pairs = check_count(num_pairs, "num_pairs", 0, np.iinfo(np.intp).max)
    pairs = np.empty((num_pairs, 2), dtype=np.intp)
    for row in range(num_pairs):
        pairs[row, 0] = tournament(rng, fitness, tournament_size)
        pairs[row, 1] = tournament(rng, fitness, tournament_size)
    return pairs


def random_groups(
    rng: np.random.Generator, population_size: int, num_groups: int
) -> list[IntArray]:
    """Randomly partition the population into groups of as equal size as possible.

    Draws:
      1. ``rng.permutation(population_size)``; the permutation is cut with
         ``np.array_split`` so the first ``population_size % num_groups`` groups hold
         one more member.

    Args:
      rng: random generator.
      population_size: number of individuals (>= 1).
      num_groups: 1 <= num_groups <= population_size.

    Returns:
      ``num_groups`` int arrays of population indices, disjoint, covering all.
    """
    population_size = check_count(population_size, "population_size", 1, np.iinfo(np.intp).max)
    num_groups = check_count(num_groups, "num_groups", 1, population_size)
    order = rng.permutation(population_size).astype(np.intp)
    return list(np.array_split(order, num_groups))


def group_winners(rng: np.random.Generator, fitness: ArrayLike, num_groups: int) -> IntArray:
    """The best of each random group (thesis 4.3, first-iteration selection).

    The winners go straight to the next generation and breed at random
    (``random_pairs``).

    Draws:
      Those of ``random_groups(rng, population_size, num_groups)``.

    Args:
      rng: random generator.
      fitness: (population_size,) fitness, larger is better.
      num_groups: number of groups (thesis: 10).

    Returns:
      (num_groups,) int population indices, winner of group g at position g.
    """
    key = as_fitness(fitness)
    groups = random_groups(rng, key.size, num_groups)
    return np.array([_best_of(key, group) for group in groups], dtype=np.intp)


def random_pairs(rng: np.random.Generator, winners: ArrayLike, num_pairs: int) -> IntArray:
    """Two distinct winners per child, uniformly at random (thesis 4.3, first iteration).

    Draws:
      1. ``a = rng.integers(0, num_winners, size=num_pairs)``: first position;
      2. ``b = rng.integers(0, num_winners - 1, size=num_pairs)``, then ``b += b >= a``
         so that b is uniform over the other positions.

    Args:
      rng: random generator.
      winners: (num_winners,) population indices, num_winners >= 2.
      num_pairs: number of children (>= 0).

    Returns:
      (num_pairs, 2) int ``[winners[a], winners[b]]`` (main parent first).
    """
    winners = np.asarray(winners, dtype=np.intp)
    if winners.ndim != 1 or winners.size < 2:
        raise ValueError(f"need a 1-D array of at least 2 winners, got shape {winners.shape}")
    num_pairs = check_count(num_pairs, "num_pairs", 0, np.iinfo(np.intp).max)
    first = rng.integers(0, winners.size, size=num_pairs)
    other = rng.integers(0, winners.size - 1, size=num_pairs)
    other = other + (other >= first)
    return np.stack([winners[first], winners[other]], axis=1).astype(np.intp)
