"""The choice among candidates on the robot (evogait.adapt.choose), checked by hand: the
first trial is the highest prior; one bad trial lowers its neighbours as the closed-form
Gaussian process says and sends the next trial far away; the stop rule fires exactly at
0.9 of the best predicted mean; the same inputs give the same answer."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest

from evogait.adapt import choose as choose_module
from evogait.adapt.choose import (
    ChoiceConfig,
    choose,
    next_candidate,
    predict,
    reached,
    standardised,
)

CFG = ChoiceConfig()
SF2, SN2 = CFG.signal_sd_m_s**2, CFG.noise_sd_m_s**2


def matern52(d: float, length: float = CFG.length_scale) -> float:
    """Matern nu = 5/2 correlation at distance d."""
    r = math.sqrt(5.0) * d / length
    return (1.0 + r + r * r / 3.0) * math.exp(-r)


# Three close candidates (0, 1, 2) and two far ones (3, 4), descriptors (m/s, m/s, deg/s).
PRIOR = [0.15, 0.14, 0.145, 0.12, 0.11]
DESC = [
    (0.15, 0.000, 0.0),
    (0.14, 0.002, 0.5),
    (0.145, -0.002, -0.5),
    (0.12, 0.030, 8.0),
    (0.11, -0.030, -8.0),
]


def test_standardised_centres_and_scales_each_component():
    x = standardised([(1.0, 5.0, 2.0), (3.0, 5.0, 2.0)])
    assert x.tolist() == [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]  # the constant ones: centred


def test_no_trial_picks_the_highest_prior_and_predicts_the_prior():
    assert next_candidate(PRIOR, DESC, {}) == 0
    assert next_candidate([0.1, 0.2, 0.2], DESC[:3], {}) == 1  # a tie: the lowest index
    mean, sd = predict(PRIOR, DESC, {})
    assert mean.tolist() == PRIOR
    assert np.allclose(sd, math.sqrt(SF2 + SN2))


def test_a_bad_trial_lowers_its_neighbours_and_the_next_is_far():
    measured = 0.02  # it walked 2 cm/s where 15 were simulated
    choice = choose(PRIOR, DESC, {0: measured})
    x = standardised(DESC)
    # The closed form of a GP with one observation at x0 of residual r:
    # mean(x) = prior(x) + k(x, x0) / (k(x0, x0) + noise) * r, sd^2 = sf2 + sn2 - k^2 / (...)
    r = measured - PRIOR[0]
    for i in range(len(PRIOR)):
        k = SF2 * matern52(float(np.linalg.norm(x[i] - x[0])))
        assert choice.mean_m_s[i] == pytest.approx(PRIOR[i] + k / (SF2 + SN2) * r, abs=1e-12)
        assert choice.sd_m_s[i] == pytest.approx(math.sqrt(SF2 + SN2 - k * k / (SF2 + SN2)))
    drop = np.asarray(PRIOR) - choice.mean_m_s
    assert drop[1] > 0.08 and drop[2] > 0.08  # the neighbours: most of the 13 cm/s
    assert drop[3] < 0.02 and drop[4] < 0.02  # the far ones: little
    assert choice.mean_m_s[1] < PRIOR[3]  # the near second-best now looks worse than 3
    assert choice.index == 3 and choice.reason is None and choice.best == 0
    ucb = choice.mean_m_s + CFG.kappa * choice.sd_m_s
    assert np.array_equal(choice.ucb_m_s, ucb)
    assert choice.index == int(np.argmax(np.where([False, True, True, True, True], ucb, -1)))


def test_a_good_trial_stops_and_the_rule_fires_exactly_at_alpha():
    assert not reached({}, [0.1])
    assert reached({0: 0.09}, [0.1, 0.05])  # 0.9 x 0.1: fires
    assert not reached({0: 0.0899}, [0.1, 0.05])
    assert reached({0: 0.045}, [0.05], alpha=0.9) and not reached({0: 0.0449}, [0.05])
    # Through the model: candidate 3's prior is set so that after measuring m on
    # candidate 0 its predicted mean is exactly m / 0.9 (and the highest).
    x = standardised(DESC)
    m = 0.10
    k3 = SF2 * matern52(float(np.linalg.norm(x[3] - x[0]))) / (SF2 + SN2)
    prior = list(PRIOR)
    prior[3] = m / 0.9 - k3 * (m - PRIOR[0])
    at = choose(prior, DESC, {0: m})
    assert int(np.argmax(at.mean_m_s)) == 3
    assert at.mean_m_s[3] == pytest.approx(m / 0.9, abs=1e-12)
    assert at.index is None and at.reason == "reached" and at.best == 0
    below = choose(prior, DESC, {0: m - 1e-6})
    assert below.reason is None and below.index is not None


def test_every_candidate_tried_stops():
    tried = {i: 0.01 for i in range(5)}
    choice = choose(PRIOR, DESC, tried, ChoiceConfig(alpha=1.0))
    assert choice.index is None and choice.reason in ("all_tried", "reached")
    low = dict(enumerate([0.01, 0.0, 0.0, 0.0, 0.0]))
    assert choose([0.5] * 5, DESC, low).reason == "all_tried"


def test_the_same_inputs_give_the_same_answer():
    tried = {0: 0.02, 3: 0.09}
    runs = [choose(PRIOR, DESC, tried) for _ in range(3)]
    for other in runs[1:]:
        assert np.array_equal(other.mean_m_s, runs[0].mean_m_s)
        assert np.array_equal(other.sd_m_s, runs[0].sd_m_s)
        assert other.index == runs[0].index
    swapped = choose(PRIOR, DESC, {3: 0.09, 0: 0.02})  # the order of the trials
    assert np.allclose(swapped.mean_m_s, runs[0].mean_m_s, atol=1e-12)
    assert swapped.index == runs[0].index


def test_a_fall_penalty_is_just_a_speed():
    fell = choose(PRIOR, DESC, {0: 0.0})
    worse = choose(PRIOR, DESC, {0: -0.05})
    assert (worse.mean_m_s[1:] < fell.mean_m_s[1:]).all()


@pytest.mark.parametrize(
    ("prior", "desc", "tried"),
    [
        ([], [], {}),
        ([0.1, 0.2], [(0.1,)], {}),
        ([0.1, float("nan")], [(0.1,), (0.2,)], {}),
        ([0.1, 0.2], [(0.1,), (0.2,)], {2: 0.1}),
        ([0.1, 0.2], [(0.1,), (0.2,)], {0: float("inf")}),
    ],
)
def test_bad_inputs_are_refused(prior, desc, tried):
    with pytest.raises(ValueError):
        choose(prior, desc, tried)


def test_bad_configs_are_refused():
    for bad in ({"alpha": 0.0}, {"alpha": 1.5}, {"kappa": -1}, {"noise_sd_m_s": 0.0}):
        with pytest.raises(ValueError):
            ChoiceConfig(**bad)


def test_the_docstring_example_runs():
    assert doctest.testmod(choose_module).failed == 0
