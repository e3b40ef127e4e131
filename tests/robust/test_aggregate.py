"""Robust fitness: each aggregate on hand-computed numbers, -inf, fall rate, metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydantic import ValidationError

from evogait.robust.aggregate import (
    RobustConfig,
    aggregate_fitness,
    merge_trial_metrics,
    tail_count,
)

VALUES = np.array([[4.0, 1.0, 3.0, 2.0]])  # sorted: 1, 2, 3, 4
NO_FALL = np.zeros_like(VALUES, dtype=bool)


def agg(values, aggregate, level=0.25, fell=None, fall_rate=0.0):
    values = np.asarray(values, dtype=float)
    fell = np.zeros(values.shape, bool) if fell is None else np.asarray(fell)
    cfg = RobustConfig(
        trials=values.shape[1], aggregate=aggregate, level=level, fall_rate=fall_rate
    )
    return aggregate_fitness(values, fell, cfg).tolist()


@pytest.mark.parametrize(
    "aggregate, level, expected",
    [
        ("mean", 0.25, 2.5),
        ("worst", 0.25, 1.0),
        ("cvar", 0.5, 1.5),  # mean of the worst ceil(0.5 * 4) = 2: (1 + 2) / 2
        ("cvar", 0.25, 1.0),  # the worst 1
        ("cvar", 0.6, 2.0),  # the worst ceil(2.4) = 3: (1 + 2 + 3) / 3
        ("cvar", 1.0, 2.5),  # all: the mean
        ("quantile", 0.25, 1.0),  # the ceil(0.25 * 4) = 1st smallest
        ("quantile", 0.5, 2.0),  # the 2nd smallest (no interpolation to 2.5)
        ("quantile", 0.6, 3.0),  # the ceil(2.4) = 3rd
        ("quantile", 1.0, 4.0),  # the largest
    ],
)
def test_each_aggregate_by_hand(aggregate, level, expected):
    assert agg(VALUES, aggregate, level) == [expected]


@pytest.mark.parametrize("level", [0.1, 0.25, 0.5, 0.75, 0.9, 1.0])
def test_quantile_is_numpys_inverted_cdf(level):
    rng = np.random.default_rng(0)
    values = rng.normal(size=(5, 8))
    expected = np.quantile(values, level, axis=1, method="inverted_cdf")
    assert agg(values, "quantile", level) == expected.tolist()


def test_tail_count_rounds_before_the_ceiling():
    assert [tail_count(25, 0.28), tail_count(4, 0.25), tail_count(3, 0.01)] == [7, 1, 1]


def test_fall_rate_takes_off_the_weighted_fraction_that_fell():
    fell = [[True, False, True, False]]  # half
    assert agg(VALUES, "mean", fell=fell, fall_rate=0.5) == [2.5 - 0.25]
    assert agg(VALUES, "worst", fell=fell, fall_rate=2.0) == [0.0]
    assert agg(VALUES, "mean", fell=fell) == [2.5]  # weight 0: falls cost nothing extra


def test_an_unstable_variant_makes_mean_worst_and_cvar_minus_inf():
    values = [[1.0, -np.inf, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0]]
    for aggregate in ("mean", "worst", "cvar"):
        out = agg(values, aggregate, level=0.5, fall_rate=1.0)
        assert out[0] == -np.inf and np.isfinite(out[1]), aggregate
    # A quantile is -inf only when at least ceil(level * K) trials are.
    assert agg(values, "quantile", level=0.25) == [-np.inf, 1.0]
    assert agg(values, "quantile", level=0.5) == [1.0, 2.0]
    assert agg([[np.nan, 1.0]], "quantile", level=0.5) == [-np.inf]  # NaN counts as -inf


def test_shapes_are_checked():
    cfg = RobustConfig(trials=2)
    with pytest.raises(ValueError, match=r"\(n, K>0\)"):
        aggregate_fitness(np.zeros((2, 2)), np.zeros((2, 3), bool), cfg)
    with pytest.raises(ValueError, match=r"\(n, K>0\)"):
        aggregate_fitness(np.zeros(2), np.zeros(2, bool), cfg)


@pytest.mark.parametrize(
    "data",
    [{"level": 0.0}, {"level": 1.5}, {"trials": -1}, {"trials": 257}, {"fall_rate": -1.0},
     {"aggregate": "median"}, {"trials": "3"}, {"K": 3}],
)  # fmt: skip
def test_bad_sections_are_refused(data):
    with pytest.raises(ValidationError):
        RobustConfig.model_validate(data)


def test_trial_metrics_merge_to_means_any_fall_and_summed_steps():
    a = {
        "distance_m": 0.2,
        "fell": False,
        "time_to_fall_s": None,
        "unstable": False,
        "zmp_error_m": None,
        "cycles": 1,
        "error": None,
        "sim_steps": 100,
        "fitness": 0.2,
    }
    b = {
        "distance_m": 0.4,
        "fell": True,
        "time_to_fall_s": 1.5,
        "unstable": False,
        "zmp_error_m": None,
        "cycles": 1,
        "error": "boom",
        "sim_steps": 50,
        "fitness": None,
    }
    m = merge_trial_metrics([a, b], 0.1, 0.5)  # fmt: skip
    assert m == {
        "distance_m": pytest.approx(0.3),
        "fell": True,
        "time_to_fall_s": 1.5,  # over the trials that fell
        "unstable": False,
        "zmp_error_m": None,
        "cycles": 1,
        "error": "trial 1: boom",
        "sim_steps": 150,
        "fitness": 0.1,
        "trials": 2,
        "fall_rate": 0.5,
        "trial_fitness": [0.2, None],
    }
    json.dumps(m, allow_nan=False)
    assert merge_trial_metrics([a], float("-inf"), 0.0)["fitness"] is None
