"""Argument checks shared by the GA operators: genomes, fitness, probabilities, counts.

Each returns its argument in the form the operators compute with, or raises ValueError
naming the argument; none draws from a generator.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def as_genome(genome: ArrayLike, name: str = "genome") -> FloatArray:
    """``genome`` as a float array with at least one timestamp (last axis).

    Args:
      genome: a genome, or a population of them.
      name: what to call it in the message.

    Returns:
      The float64 array; ValueError otherwise.
    """
    array = np.asarray(genome, dtype=np.float64)
    if array.ndim < 1 or array.shape[-1] < 1:
        raise ValueError(f"{name} needs at least one timestamp (last axis), got {array.shape}")
    return array


def as_fitness(fitness: ArrayLike) -> FloatArray:
    """Fitness as a 1-D float array with nan replaced by -inf (a failed evaluation)."""
    array = np.asarray(fitness, dtype=np.float64)
    if array.ndim != 1 or array.size < 1:
        raise ValueError(f"fitness must be a non-empty 1-D array, got shape {array.shape}")
    return np.where(np.isnan(array), -np.inf, array)


def check_probability(value: float, name: str) -> float:
    """``value`` as a float in [0, 1]; ValueError naming ``name`` otherwise."""
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {value}")
    return float(value)


def check_non_negative(value: float, name: str) -> float:
    """``value`` as a float >= 0; ValueError naming ``name`` otherwise."""
    if not value >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {value}")
    return float(value)


def check_count(value: int, name: str, low: int, high: int) -> int:
    """``value`` as an int in [low, high]; ValueError naming ``name`` otherwise."""
    if int(value) != value or not low <= value <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value}")
    return int(value)


def motor_bound(bound: ArrayLike) -> FloatArray:
    """Scalar or per-motor (num_motors,) bound, shaped to broadcast over timestamps."""
    bound = np.asarray(bound, dtype=np.float64)
    return bound[..., None] if bound.ndim >= 1 else bound
