"""The recording format: round trip, and one line for every kind of bad file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evogait.recording import (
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


HUGE = 10**400  # a 400-digit integer: JSON reads it exactly, float() overflows


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 24 else text[:21] + "..."


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("goal_t_s", [0.0, 0.024, HUGE], "times 0..86400 s"),
        ("goal_t_s", [0.0, 0.024, 1e9], "times 0..86400 s"),
        ("goal_t_s", [-1.0, 0.024, 0.048], "times 0..86400 s"),
        ("sample_t_s", [[0.002], [0.026], [HUGE]], "times 0..86400 s"),
        ("sample_t_s", [[0.002], [0.026], [1e9]], "times 0..86400 s"),
        ("sample_t_s", [[0.002], ["0.026"], [0.05]], "array of rows of numbers"),
        ("sample_t_s", [[0.002], [True], [0.05]], "array of rows of numbers"),
        ("goal_ticks", [[512, 500], [520, HUGE], [530, 510]], "whole ticks"),
        ("goal_ticks", [[512, 500], [520, -HUGE], [530, 510]], "whole ticks"),
        ("goal_slope", [32, HUGE, 32], "goal_slope"),
        ("goal_slope", [32, 1e300, 32], "goal_slope"),
        ("position_ticks", [[500], [HUGE], [506]], "whole ticks"),
        ("speed", [[0], [HUGE], [-12]], "speed: must be whole register units"),
        ("speed", [[0], [1024], [-12]], "speed: must be whole register units"),
        ("load", [[3], [-1024], [20]], "load: must be whole register units"),
        ("load", [[3], [-HUGE], [20]], "load: must be whole register units"),
        ("voltage_v", [[11.4], [HUGE], [11.3]], "voltage_v"),
        ("voltage_v", [[11.4], [-0.1], [11.3]], "voltage_v"),
        ("mass_kg", HUGE, "mass_kg"),
        ("mass_kg", -HUGE, "mass_kg"),
        ("mass_kg", True, "mass_kg"),
        ("format_version", HUGE, "format_version"),
        ("kind", [1] * 10_000, "kind"),
        ("settings", {"cycles": HUGE}, "settings"),
        ("settings", {"nested": [[{"x": 1e300 * 1e300}]]}, "settings"),
        ("calibration", {"offsets": [HUGE]}, "calibration"),
    ],
    ids=_short,
)
def test_every_number_is_bounded_on_read(tmp_path, field, value, needle):
    doc = {**recording_to_dict(_rec()), field: value}
    text = json.dumps(doc)  # inf and NaN become JSON's Infinity / NaN extensions
    assert len(text) < 100_000
    (tmp_path / "r.json").write_text(text)
    with pytest.raises(RecordingError, match=needle) as err:
        load_recording(tmp_path / "r.json")
    message = str(err.value)
    assert "\n" not in message and len(message) < 300, message
    assert f"{field}:" in message


@pytest.mark.parametrize(
    "field, value",
    [
        ("goal_t_s", [0.0, 0.024, 86_400.0]),
        ("speed", [[0], [1023], [-1023]]),
        ("voltage_v", [[25.5], [None], [0.0]]),
        ("settings", {"cycles": 2**53, "note": None, "rates": [1.5, -3]}),
    ],
)
def test_numbers_at_their_bounds_load(tmp_path, field, value):
    doc = {**recording_to_dict(_rec()), field: value}
    (tmp_path / "r.json").write_text(json.dumps(doc))
    rec = load_recording(tmp_path / "r.json")
    got = getattr(rec, field)
    if isinstance(value, dict):
        assert got == value
    else:
        expected = np.array(
            [[np.nan if x is None else x for x in row] for row in value]
            if isinstance(value[0], list)
            else value,
            dtype=float,
        )
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"speed": np.array([[0], [5000], [1]])}, "speed"),
        ({"sample_t_s": np.array([[0.002], [0.026], [1e9]])}, "sample_t_s"),
        ({"voltage_v": np.array([[11.0], [np.inf], [11.0]])}, "voltage_v"),
        ({"mass_kg": float("nan")}, "mass_kg"),
        ({"kind": ["gait"]}, "kind"),
    ],
)
def test_a_recording_made_in_code_is_bounded_too(change, needle):
    with pytest.raises(RecordingError, match=needle):
        _rec(**change)
