"""The recording format: round trip, and one line for every kind of bad file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evogait.hardware.recording import (
    Recording,
    RecordingError,
    load_recording,
    recording_to_dict,
    save_recording,
)


def _rec(**change) -> Recording:
    base = dict(
        robot="bioloid-a",
        kind="gait",
        servo_ids=(1, 2),
        sampled_ids=(2,),
        goal_t_s=np.array([0.0, 0.024, 0.048]),
        goal_ticks=np.array([[512, 500], [520, 505], [530, 510]]),
        goal_slope=np.array([32, 32, 32]),
        sample_t_s=np.array([[0.002], [0.026], [0.05]]),
        position_ticks=np.array([[500], [502], [506]]),
        speed=np.array([[0], [40], [-12]]),
        load=np.array([[3], [-100], [20]]),
        voltage_v=np.array([[11.4], [np.nan], [11.3]]),
        mass_kg=1.7,
        calibration={"robot": "bioloid-a"},
        settings={"gait": "original", "cycles": 1},
    )
    return Recording(**{**base, **change})


def test_round_trip_keeps_every_field(tmp_path):
    rec = _rec()
    path = save_recording(rec, tmp_path / "r.json")
    back = load_recording(path)
    for name in ("goal_t_s", "goal_ticks", "goal_slope", "sample_t_s", "position_ticks"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name))
    np.testing.assert_array_equal(back.voltage_v, rec.voltage_v)  # NaN stays NaN (null)
    assert back.speed.tolist() == [[0], [40], [-12]] and back.settings == rec.settings
    assert json.loads(path.read_text())["voltage_v"][1] == [None]
    assert back.sample_rate_hz == pytest.approx(2 / 0.048)


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"format_version": 9}, "format_version"),
        ({"robot": "bioloid-z"}, "robot"),
        ({"kind": "dance"}, "kind"),
        ({"servo_ids": [1, 1]}, "servo_ids"),
        ({"servo_ids": [1, 99]}, "servo_ids"),
        ({"goal_t_s": [0.0, 0.02]}, "goal_ticks"),
        ({"goal_t_s": [0.0, 0.03, 0.02]}, "times must not decrease"),
        ({"goal_ticks": [[512, 500], [520, 505], [530, 1024]]}, "whole ticks"),
        ({"goal_ticks": [[512, 500], [520, 505.5], [530, 510]]}, "whole numbers"),
        ({"goal_slope": [32, 33, 32]}, "goal_slope"),
        ({"position_ticks": [[500], [502]]}, "position_ticks"),
        ({"sample_t_s": [[0.0], [1e400], [2.0]]}, "finite"),
        ({"mass_kg": 50}, "mass_kg"),
        ({"settings": []}, "settings"),
        ({"extra": 1}, "unknown key"),
        ({"format": "x"}, "not an evogait recording"),
    ],
)
def test_a_bad_document_is_one_line(tmp_path, change, needle):
    doc = {**recording_to_dict(_rec()), **change}
    (tmp_path / "r.json").write_text(json.dumps(doc))
    with pytest.raises(RecordingError, match=needle) as err:
        load_recording(tmp_path / "r.json")
    assert "\n" not in str(err.value)


def test_truncated_or_missing_files_are_one_line(tmp_path):
    path = save_recording(_rec(), tmp_path / "r.json")
    path.write_text(path.read_text()[:100])
    with pytest.raises(RecordingError, match="not valid JSON"):
        load_recording(path)
    with pytest.raises(RecordingError, match="no such"):
        load_recording(tmp_path / "missing.json")
