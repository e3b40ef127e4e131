"""Robust fitness: one individual's K fitnesses on random variants made into one number.

``[robust]`` (``RobustConfig``) sets K (``trials``; 0 = off, every individual is played
once on the nominal robot) and how the K values are aggregated. Every individual of a
generation meets the same K variants (``sampler.variants`` of (seed, stage,
generation)), so their aggregates compare like with like (common random numbers).

A variant whose physics went unstable scores -inf (``score``). Such a trial makes
'mean', 'worst' and 'cvar' (which always includes the worst value) -inf, so an
individual that breaks the simulator on any variant never wins; 'quantile' is -inf only
when at least ceil(level * K) trials are. The fall-rate penalty leaves -inf as it is.

Example:
  >>> import numpy as np
  >>> values = np.array([[1.0, 2.0, 3.0, 4.0]])
  >>> fell = np.array([[False, True, False, False]])
  >>> aggregate_fitness(values, fell, RobustConfig(trials=4)).tolist()
  [2.5]
  >>> aggregate_fitness(values, fell, RobustConfig(trials=4, aggregate="cvar", level=0.5)).tolist()
  [1.5]
  >>> aggregate_fitness(values, fell, RobustConfig(trials=4, fall_rate=2.0)).tolist()
  [2.0]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from pydantic import Field

from evogait.fitness import MAX_WEIGHT
from evogait.metrics import DESCRIPTOR_KEYS
from evogait.section import Section

MAX_TRIALS = 256
"""Most variants per individual: 256 rollouts each, for every individual of every generation."""
AGGREGATES = ("mean", "quantile", "worst", "cvar")
"""How K fitnesses become one: their mean, a lower quantile, the minimum, or the mean of
the worst fraction (conditional value at risk)."""


class RobustConfig(Section):
    """``[robust]``: fitness over K random physics variants (``[randomise]`` ranges).

    A config without this section is a nominal run (trials 0): that default must stay,
    since run directories written before the section existed rely on it.
    """

    trials: int = Field(0, ge=0, le=MAX_TRIALS)
    """Variants K each individual is played on; 0: once, on the nominal robot."""
    aggregate: Literal[AGGREGATES] = "mean"  # type: ignore[valid-type]
    """'mean', 'quantile' (the lower `level` quantile), 'worst' (the minimum) or 'cvar'
    (the mean of the worst ceil(level * K) values)."""
    level: float = Field(0.25, gt=0, le=1)
    """Quantile level of 'quantile', tail fraction of 'cvar' (0 < level <= 1)."""
    fall_rate: float = Field(0.0, ge=0, le=MAX_WEIGHT)
    """Weight in m of the fraction of variants the gait fell on, taken off the aggregate."""


def tail_count(k: int, level: float) -> int:
    """ceil(level * K) (at least 1): how many of the worst values 'quantile'/'cvar' use."""
    # round() first: 0.28 * 25 is 7.000000000000001, whose ceiling would be 8.
    return max(1, math.ceil(round(level * k, 9)))


def aggregate_fitness(values: np.ndarray, fell: np.ndarray, cfg: RobustConfig) -> np.ndarray:
    """One robust fitness per individual from its K per-variant fitnesses.

    'quantile' is the ceil(level * K)-th smallest value: numpy's
    ``np.quantile(..., method="inverted_cdf")`` (no interpolation, so a -inf neighbour
    never makes NaN; level * K is rounded to 9 decimals first); 'worst' is the minimum;
    'cvar' is the mean of the ceil(level * K) smallest values (level 1: the mean). Then
    ``fall_rate * (fraction of the K variants that fell)`` is subtracted.

    Args:
      values: (n, K) fitness in m of individual i on variant k; -inf for a failed rollout
        (NaN counts as -inf).
      fell: (n, K) bool, whether individual i fell on variant k.
      cfg: the aggregate, its level and the fall-rate weight.

    Returns:
      (n,) float64 robust fitness, -inf where an aggregate met a failed rollout.
    """
    v = np.asarray(values, dtype=np.float64)
    f = np.asarray(fell, dtype=bool)
    if v.ndim != 2 or v.shape != f.shape or v.shape[1] == 0:
        raise ValueError(f"values and fell must both be (n, K>0), got {v.shape} and {f.shape}")
    v = np.where(np.isnan(v), -np.inf, v)
    k = v.shape[1]
    worst_first = np.sort(v, axis=1)
    tail = tail_count(k, cfg.level)
    if cfg.aggregate == "mean":
        out = v.mean(axis=1)
    elif cfg.aggregate == "worst":
        out = worst_first[:, 0]
    elif cfg.aggregate == "quantile":
        out = worst_first[:, tail - 1]
    else:  # cvar
        out = worst_first[:, :tail].mean(axis=1)
    if cfg.fall_rate:
        # -inf stays -inf; a finite aggregate is lowered by the weighted fall fraction.
        out = out - cfg.fall_rate * f.mean(axis=1)
    return out


def _mean_of(values: list[Any]) -> Any:
    """Mean of the numbers that are set (None where none is); equal ints stay an int."""
    nums = [v for v in values if v is not None]
    if not nums:
        return None
    if all(isinstance(v, int) for v in nums) and len(set(nums)) == 1:
        return nums[0]
    return float(np.mean(nums))


def _median_of(values: list[Any]) -> float | None:
    """Median of the numbers that are set (None where none is)."""
    nums = [v for v in values if v is not None]
    return float(np.median(nums)) if nums else None


def merge_trial_metrics(trials: Sequence[dict], fitness: float, fell_rate: float) -> dict:
    """One individual's metrics over its K variant rollouts (``score.score`` dicts).

    Numbers are the mean over the trials where they are set (time_to_fall_s: over those
    that fell; a value that is the same int on every trial, like cycles, stays that int),
    except the behaviour descriptors (``metrics.DESCRIPTOR_KEYS``: forward speed, turn
    rate, lateral speed), which are the median over the trials where they are set (None
    where none is): a descriptor measured on randomised robots is noisy, and one odd
    variant must not move a gait to another cell of a repertoire;
    'fell' and 'unstable' are True if any trial was; 'error' is the first trial's error
    as 'trial t: ...'; 'sim_steps' is the sum. Added: 'fitness' (the aggregate, None if
    not finite), 'trials' (K), 'fall_rate' (fraction of trials that fell) and
    'trial_fitness' (the K per-variant fitnesses, None where not finite).

    Args:
      trials: the K metrics dicts of one individual, in trial order.
      fitness: its aggregate fitness (``aggregate_fitness``).
      fell_rate: fraction of the K trials it fell on.

    Returns:
      A JSON-serialisable dict with the keys of one trial's metrics plus those above.
    """
    out: dict[str, Any] = {}
    for key in trials[0]:
        vals = [m.get(key) for m in trials]
        if key in ("fell", "unstable"):
            out[key] = any(bool(v) for v in vals)
        elif key == "error":
            errs = [f"trial {t}: {v}" for t, v in enumerate(vals) if v is not None]
            out[key] = errs[0] if errs else None
        elif key == "sim_steps":
            out[key] = int(sum(v or 0 for v in vals))
        elif key in DESCRIPTOR_KEYS:
            out[key] = _median_of(vals)
        elif all(v is None or (isinstance(v, int | float) and not isinstance(v, bool))
                 for v in vals):  # fmt: skip
            out[key] = _mean_of(vals)
        else:
            out[key] = vals[0]  # not a number: the first trial's
    out["fitness"] = float(fitness) if math.isfinite(fitness) else None
    out["trials"] = len(trials)
    out["fall_rate"] = float(fell_rate)
    out["trial_fitness"] = [m.get("fitness") for m in trials]
    return out


__all__ = [
    "AGGREGATES",
    "MAX_TRIALS",
    "RobustConfig",
    "aggregate_fitness",
    "merge_trial_metrics",
    "tail_count",
]
