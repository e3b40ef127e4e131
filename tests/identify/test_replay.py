"""Replay: the zero-order hold of goal rows, segments, and the error in ticks."""

from __future__ import annotations

import time

import numpy as np
import pytest
from ground_truth import NOMINAL, TRUTH

from evogait.identify import replay
from evogait.identify.replay import ReplayGait
from evogait.recording import Recording, RecordingError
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


def _step(goal_t: np.ndarray, slopes: np.ndarray, sample_t: np.ndarray) -> Recording:
    """A one-servo step recording of goal rows at ``goal_t`` with ``slopes``."""
    return Recording(
        robot="bioloid-a", kind="step", servo_ids=(13,), sampled_ids=(13,),
        goal_t_s=goal_t, goal_ticks=np.full((len(goal_t), 1), 300),
        goal_slope=slopes, sample_t_s=sample_t[:, None],
        position_ticks=np.full((len(sample_t), 1), 300),
    )  # fmt: skip


@pytest.mark.parametrize(
    "changes, spacing_s, refused",
    [
        (20_000, 0.001, "20000 slope changes; a replay takes at most 9999"),
        (10_000, 0.001, "10000 slope changes"),
        (9_000, 0.3, "a replay would simulate 4050.5 s in 9001 segment\\(s\\); at most 3600 s"),
        (5_000, 0.001, None),  # 1,500 s of settles: replayable
    ],
)
def test_slope_changes_are_bounded(changes, spacing_s, refused):
    t = np.arange(changes + 1) * spacing_s
    slopes = np.where(np.arange(changes + 1) % 2, 16, 32)
    rec = _step(t, slopes, t + spacing_s / 2)
    start = time.monotonic()
    if refused is None:
        segs = replay.segments(rec)
        assert len(segs) == changes + 1
        assert [s.slope for s in segs[:3]] == [32, 16, 32]
        assert all(len(s.sample_t_s) == 1 for s in segs)
    else:
        with pytest.raises(RecordingError, match=refused):
            replay.segments(rec)
    assert time.monotonic() - start < 2.0  # counted, not simulated


@pytest.mark.parametrize(
    "kind, last_sample_s, refused",
    [
        ("step", 5000.0, "a replay would simulate 5000.3 s"),
        ("gait", 3599.6, "a replay would simulate 3600.1 s"),  # 3599.6 + 0.5 s settle
        ("gait", 3599.4, None),
        ("step", 60.0, None),
    ],
)
def test_the_simulated_time_of_a_replay_is_bounded(kind, last_sample_s, refused):
    rec = Recording(
        robot="bioloid-a", kind=kind, servo_ids=(13,), sampled_ids=(13,),
        goal_t_s=np.array([0.0, 1.0]), goal_ticks=np.array([[300], [320]]),
        goal_slope=np.array([32, 32]), sample_t_s=np.array([[0.5], [last_sample_s]]),
        position_ticks=np.array([[300], [320]]),
    )  # fmt: skip
    if refused is None:
        (seg,) = replay.segments(rec)
        assert seg.gait.period_s == pytest.approx(last_sample_s + 0.01)
    else:
        with pytest.raises(RecordingError, match=refused) as err:
            replay.segments(rec)
        assert "\n" not in str(err.value)
