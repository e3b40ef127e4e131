"""Synthetic recordings of the ground-truth robot (``ground_truth.TRUTH``)."""

from __future__ import annotations

import numpy as np
import pytest
from ground_truth import TRUTH

from evogait.identify import synthetic


@pytest.fixture(scope="session")
def recordings():
    """(step recording on the stand, gait recording on the floor) of TRUTH."""
    rng = np.random.default_rng(0)
    return synthetic.step_recording(rng, TRUTH), synthetic.gait_recording(rng, TRUTH)
