"""Replay: the zero-order hold of goal rows, segments, and the error in ticks."""

from __future__ import annotations

import numpy as np
import pytest
from ground_truth import NOMINAL, TRUTH

from evogait.hardware.recording import Recording, RecordingError
from evogait.identify import replay
from evogait.identify.replay import ReplayGait
from evogait.sim.rollout import Simulator


def test_replay_gait_holds_each_row():
    g = ReplayGait(np.array([0.0, 0.1]), np.array([[1.0, 2.0], [3.0, 4.0]]), 0.3)
    out = g.joint_targets(np.array([0.0, 0.05, 0.0999, 0.1, 0.25]))
    assert out[:, 0].tolist() == [1.0, 1.0, 1.0, 3.0, 3.0]


def test_step_recording_splits_by_slope(recordings):
    step, gait = recordings
    segs = replay.segments(step)
    assert [s.slope for s in segs] == [16, 32, 64]
    assert all(s.on_stand for s in segs)
    assert sum(len(s.sample_t_s) for s in segs) == len(step.sample_t_s)
    (g,) = replay.segments(gait)
    assert not g.on_stand and g.slope is None and g.gait.goal_t_s[0] == 0.0


def test_truth_replays_to_the_noise_floor(recordings):
    segs = [s for r in recordings for s in replay.segments(r)]
    with Simulator(num_threads=1) as sim:
        truth = replay.replay_error(sim, segs, TRUTH)
        nominal = replay.replay_error(sim, segs, NOMINAL)
    # +-1 tick uniform noise, then rounding: sqrt(1/3 + 1/12) = 0.65 ticks RMS.
    assert truth < 0.8
    assert nominal > 3 * truth


def test_no_sample_after_the_goals_is_refused():
    rec = Recording(
        robot="bioloid-a", kind="step", servo_ids=(13,), sampled_ids=(13,),
        goal_t_s=np.array([1.0]), goal_ticks=np.array([[300]]), goal_slope=np.array([32]),
        sample_t_s=np.array([[0.5]]), position_ticks=np.array([[300]]),
    )  # fmt: skip
    with pytest.raises(RecordingError, match="no sample after the first goal"):
        replay.segments(rec)
