"""Cycle closure (thesis 4.5): the gap between the first and last timestamp of a cycle,
and pulling the two toward each other; ``clip_genome`` keeps genes within bounds.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from evogait.evolve.operators.checks import FloatArray, as_genome, check_probability, motor_bound


def closure_gap(genome: ArrayLike) -> FloatArray:
    """Gap between the last and first timestamp of each motor, g[:, -1] - g[:, 0].

    Args:
      genome: (num_motors, num_timestamps).

    Returns:
      (num_motors,) gap in genome units (0 for a cycle that closes).
    """
    genome = as_genome(genome)
    return genome[..., -1] - genome[..., 0]


def cycle_closure(genome: ArrayLike, strength: float) -> FloatArray:
    """Pull the first and last timestamp of each motor toward each other (thesis 4.5).

    With gap = g[:, -1] - g[:, 0]: g[:, 0] += strength * gap / 2 and
    g[:, -1] -= strength * gap / 2, so the gap shrinks by the factor (1 - strength).

    Args:
      genome: (num_motors, num_timestamps).
      strength: in [0, 1]; 0 leaves the genome as is, 1 closes the gap exactly.

    Returns:
      (num_motors, num_timestamps) new genome.
    """
    genome = as_genome(genome)
    strength = check_probability(strength, "strength")
    if genome.shape[-1] < 2:
        return genome.copy()
    pull = strength * closure_gap(genome) / 2.0
    closed = genome.copy()
    closed[..., 0] += pull
    closed[..., -1] -= pull
    return closed


def clip_genome(genome: ArrayLike, lo: ArrayLike, hi: ArrayLike) -> FloatArray:
    """Clip every gene to [lo, hi].

    Args:
      genome: (num_motors, num_timestamps), or (P, num_motors, num_timestamps).
      lo: scalar or (num_motors,) lower bound per motor.
      hi: scalar or (num_motors,) upper bound per motor, >= lo.

    Returns:
      New clipped array of the genome's shape.
    """
    genome = as_genome(genome)
    lo_b, hi_b = motor_bound(lo), motor_bound(hi)
    if np.any(lo_b > hi_b):
        raise ValueError("lo must not exceed hi")
    return np.clip(genome, lo_b, hi_b)
