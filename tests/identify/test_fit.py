"""identify recovers known parameters from synthetic recordings (issue 12's main check).

Staged like Tan's identification: the servo (kp, damping, latency) from the step test
on the stand, then the torso CoM from the gait on the floor with that servo. The joint
fit of all four at once is benchmarks/identification.py (it needs more evaluations).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from ground_truth import NOMINAL, TRUTH

from evogait.errors import InputError
from evogait.identify import identify, synthetic
from evogait.identify.replay import replay_error, segments
from evogait.identify.space import Space
from evogait.sim.rollout import Simulator


@pytest.fixture(scope="module")
def staged(recordings):
    step, gait = recordings
    servo = identify([step], ("kp", "damping", "latency"), seed=0, restarts=1, max_evals=100)
    body = identify([gait], ("torso_com",), seed=0, restarts=1, max_evals=60, nominal=servo.params)
    return servo, body


def test_servo_recovered_from_the_step_test(staged):
    servo, _ = staged
    kp, damping, latency = servo.fitted
    assert kp == pytest.approx(TRUTH.servo.stiffness_scale, rel=0.1)
    assert damping == pytest.approx(TRUTH.servo.damping_scale, rel=0.15)
    assert latency == pytest.approx(TRUTH.servo.latency_s, abs=0.005)
    assert servo.error_before > 5 * servo.error_after
    assert servo.error_after < 0.8  # the noise floor: 0.65 ticks


def test_torso_com_recovered_from_the_gait(staged):
    _, body = staged
    assert body.fitted == pytest.approx(TRUTH.torso_com_offset_m[:2], abs=0.002)
    assert body.error_before > body.error_after
    assert body.params.servo == staged[0].params.servo


def test_same_seed_same_fit(recordings):
    step, _ = recordings
    runs = [identify([step], ("kp", "latency"), seed=3, restarts=2, max_evals=10) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].fitted, runs[1].fitted)
    np.testing.assert_array_equal(runs[0].spread_min, runs[1].spread_min)
    assert runs[0].restart_errors == runs[1].restart_errors
    assert (runs[0].spread_min <= runs[0].fitted).all()
    assert (runs[0].fitted <= runs[0].spread_max).all()


def test_bad_parameter_name_is_refused(recordings):
    with pytest.raises(InputError, match="unknown parameter 'stiffness'"):
        identify(recordings, ("stiffness",))


@pytest.fixture(scope="module")
def short_step():
    """A step test of TRUTH at one slope (1.05 s: about 60 ms a replay)."""
    return synthetic.step_recording(np.random.default_rng(1), TRUTH, slopes=(32,))


def test_one_parameter_is_fitted_by_a_bounded_search(short_step):
    start = replace(TRUTH, servo=replace(TRUTH.servo, latency_s=NOMINAL.servo.latency_s))
    lines: list[str] = []
    fit = identify(
        [short_step], ("latency",), restarts=2, max_evals=25, nominal=start,
        progress_fn=lines.append,
    )  # fmt: skip
    assert fit.method == "bounded Brent" and fit.labels == ("latency_s",)
    assert fit.nominal == pytest.approx([0.0174])
    # Latency acts in whole physics steps (2.5 ms): the truth's step is found.
    (latency,) = fit.fitted
    assert latency == pytest.approx(TRUTH.servo.latency_s, abs=0.0025)
    with Simulator(num_threads=1) as sim:
        at_truth = replay_error(sim, segments(short_step), TRUTH)
    assert fit.error_after <= at_truth + 1e-9
    assert fit.error_before > 5 * fit.error_after
    assert len(fit.restart_errors) == 2 and min(fit.restart_errors) == fit.error_after
    assert fit.spread_min[0] <= latency <= fit.spread_max[0]
    assert fit.spread_max[0] - fit.spread_min[0] < 0.0025  # both restarts agree
    assert fit.evaluations <= 2 * 25 + 1
    assert any(line.startswith("restart 2/2: ") for line in lines)


@pytest.mark.parametrize("name", ["damping", "armature", "friction", "backlash", "floor_friction"])
def test_every_one_coordinate_parameter_fits(short_step, name):
    fit = identify([short_step], (name,), restarts=1, max_evals=3, nominal=TRUTH)
    space = Space((name,), TRUTH)
    assert fit.method == "bounded Brent"
    assert fit.evaluations == 4  # the nominal values, then max_evals
    assert space.lo[0] <= fit.fitted[0] <= space.hi[0]
    assert fit.error_after <= fit.error_before and np.isfinite(fit.error_after)


@pytest.mark.parametrize("seed", [0, 1, 4_294_967, 4_294_968, 2**32, 2**63 - 1])
def test_every_cli_seed_seeds_pycma(seed):
    from evogait.identify.fit import pycma_seed

    seeds = [pycma_seed(seed, r) for r in range(3)]
    assert all(1 <= s <= 2**32 - 1 for s in seeds)
    if 1000 * seed + 2 < 2**32 - 1:  # today's seeds, unchanged
        assert seeds == [1000 * seed + r + 1 for r in range(3)]
    assert len(set(seeds)) == 3


@pytest.mark.parametrize("params", [("kp", "latency"), ("latency",)])
def test_a_large_seed_fits_and_repeats(short_step, params):
    runs = [
        identify([short_step], params, seed=2**63 - 1, restarts=2, max_evals=4) for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].fitted, runs[1].fitted)
    assert runs[0].restart_errors == runs[1].restart_errors
    other = identify([short_step], params, seed=4_294_968, restarts=2, max_evals=4)
    assert other.restart_errors[1] != runs[0].restart_errors[1]  # another seed, another draw


@pytest.mark.parametrize("seed", [-1, 2**63, 1.5, True])
def test_a_seed_out_of_range_is_refused(short_step, seed):
    with pytest.raises(InputError, match="seed"):
        identify([short_step], ("kp", "latency"), seed=seed, max_evals=2)


@pytest.mark.parametrize("params", [("kp", "latency"), ("latency",)])
def test_nothing_better_than_nominal_keeps_the_nominal(short_step, params):
    """Started at the truth, a tiny budget finds nothing better: the fit is the nominal
    values with their own error, never a worse candidate with a better-looking error."""
    fit = identify([short_step], params, seed=0, restarts=2, max_evals=2, nominal=TRUTH)
    np.testing.assert_array_equal(fit.fitted, fit.nominal)
    assert fit.params == TRUTH
    assert fit.error_after == fit.error_before == fit.restart_errors[0]
    assert fit.restart_errors[1] >= fit.error_after
    with Simulator(num_threads=1) as sim:
        assert replay_error(sim, segments(short_step), fit.params) == fit.error_after
