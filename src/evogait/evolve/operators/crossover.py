"""Crossover of the thesis' GA (section 4.4, fig. 4.3-4.4): uniform, and constrained to
the main parent's range of motion.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from evogait.evolve.operators.checks import (
    FloatArray,
    as_genome,
    check_non_negative,
    check_probability,
)


def _check_parents(main: ArrayLike, second: ArrayLike) -> tuple[FloatArray, FloatArray]:
    main = as_genome(main, "main")
    second = as_genome(second, "second")
    if main.shape != second.shape:
        raise ValueError(f"parents differ in shape: {main.shape} vs {second.shape}")
    return main, second


def _second_mask(rng: np.random.Generator, shape: tuple[int, ...], p_second: float) -> NDArray:
    p_second = check_probability(p_second, "p_second")
    return rng.random(shape) < p_second


def uniform_crossover(
    rng: np.random.Generator, main: ArrayLike, second: ArrayLike, p_second: float = 0.5
) -> FloatArray:
    """Uniform crossover per gene (thesis 4.4, fig. 4.3).

    Draws:
      1. ``rng.random(main.shape)``; gene (i, j) comes from ``second`` where the draw
         is < p_second, else from ``main`` (p_second = 0: all main, 1: all second).

    Args:
      rng: random generator.
      main: (num_motors, num_timestamps) main parent.
      second: same shape, second parent.
      p_second: probability of taking a gene from the second parent (thesis: 0.5).

    Returns:
      (num_motors, num_timestamps) child.
    """
    main, second = _check_parents(main, second)
    take_second = _second_mask(rng, main.shape, p_second)
    return np.where(take_second, second, main)


def motion_range(main: ArrayLike, min_range: float = 0.0) -> tuple[FloatArray, FloatArray]:
    """Acceptable range of motion around each gene of the main parent (thesis fig. 4.4).

    The half-width is the larger of the motor's move into and out of the timestamp,
    w[i, j] = max(|m[i,j] - m[i,j-1]|, |m[i,j+1] - m[i,j]|, min_range), with periodic
    indices; the range is [m[i,j] - w[i,j], m[i,j] + w[i,j]].

    Args:
      main: (num_motors, num_timestamps) main parent.
      min_range: floor of the half-width (same units as the genome), so a plateau
        still allows some motion.

    Returns:
      (lo, hi), each (num_motors, num_timestamps).
    """
    main = as_genome(main, "main")
    min_range = check_non_negative(min_range, "min_range")
    move_in = np.abs(main - np.roll(main, 1, axis=-1))  # from timestamp j-1 to j
    move_out = np.abs(np.roll(main, -1, axis=-1) - main)  # from timestamp j to j+1
    half_width = np.maximum(np.maximum(move_in, move_out), min_range)
    return main - half_width, main + half_width


def constrained_uniform_crossover(
    rng: np.random.Generator,
    main: ArrayLike,
    second: ArrayLike,
    p_second: float = 0.5,
    min_range: float = 0.0,
) -> FloatArray:
    """Uniform crossover whose second-parent genes are clamped to ``motion_range(main)``.

    Thesis 4.4, fig. 4.4: a gene taken from the second parent must lie within the main
    parent's acceptable range of motion; outside, it is set to the limit it crossed.

    Draws:
      Same as ``uniform_crossover``: 1. ``rng.random(main.shape)`` (< p_second: take
      the clamped second-parent gene).

    Args:
      rng: random generator.
      main: (num_motors, num_timestamps) main parent.
      second: same shape, second parent.
      p_second: probability of taking a gene from the second parent.
      min_range: floor of the range half-width (see ``motion_range``).

    Returns:
      (num_motors, num_timestamps) child.
    """
    main, second = _check_parents(main, second)
    take_second = _second_mask(rng, main.shape, p_second)
    lo, hi = motion_range(main, min_range)
    return np.where(take_second, np.clip(second, lo, hi), main)


CROSSOVERS: dict[str, Callable[..., FloatArray]] = {
    "uniform": lambda rng, main, second, p_second, min_range: uniform_crossover(
        rng, main, second, p_second
    ),
    "constrained": constrained_uniform_crossover,
}
"""Crossover kinds: name -> fn(rng, main, second, p_second, min_range) (config literal)."""


def crossover(
    rng: np.random.Generator,
    main: ArrayLike,
    second: ArrayLike,
    kind: str,
    p_second: float = 0.5,
    min_range: float = 0.0,
) -> FloatArray:
    """Dispatch to a crossover by name, ``kind`` in ``CROSSOVERS``.

    Draws: those of the chosen operator. ``min_range`` is ignored by "uniform".
    """
    if kind not in CROSSOVERS:
        raise ValueError(f"unknown crossover {kind!r}; expected one of {tuple(CROSSOVERS)}")
    return CROSSOVERS[kind](rng, main, second, p_second, min_range)
