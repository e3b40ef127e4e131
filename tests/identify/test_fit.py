"""identify recovers known parameters from synthetic recordings (issue 12's main check).

Staged like Tan's identification: the servo (kp, damping, latency) from the step test
on the stand, then the torso CoM from the gait on the floor with that servo. The joint
fit of all four at once is benchmarks/identification.py (it needs more evaluations).
"""

from __future__ import annotations

import numpy as np
import pytest
from ground_truth import TRUTH

from evogait.errors import InputError
from evogait.identify import identify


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
