"""Gait files: exact save/load round trips, one test per bad input, atomic saves."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from evogait.gait import (
    GAITS,
    FourierGait,
    GaitFileError,
    MatrixGait,
    PolynomialGait,
    SinusoidGait,
    gait_from_dict,
    gait_to_dict,
    load_gait,
    load_gait_file,
    original_gait,
    save_gait,
    servo_range_problem,
)
from evogait.gait.base import MAX_HARMONICS, MAX_PERIOD_S, MAX_TIMESTAMPS, MIN_PERIOD_S
from evogait.gait.file import MAX_FILE_BYTES
from evogait.robot.bioloid_a.constants import GAIT_IDS

HOLD = {1: 333.5, 2: 690.0}


def matrix_gait(num_timestamps: int = 8) -> MatrixGait:
    table = 500.0 + 30.0 * np.cos(np.arange(10 * num_timestamps).reshape(10, -1))
    return MatrixGait(table=table, motor_ids=GAIT_IDS, units="ax12", period_s=1.5, hold=HOLD)


def example(name: str) -> Any:
    """One in-range gait per representation, 10 motors."""
    gait = matrix_gait(16)
    if name == "matrix":
        return gait
    options = {
        "polynomial": {"orders": 5},
        "sinusoid": {"b": 1},
        "fourier": {"num_harmonics": 3},
    }[name]
    return GAITS[name].from_matrix(gait, **options)


def write(path: Path, document: Any) -> Path:
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return path


def load_error(tmp_path: Path, document: Any) -> str:
    """Write ``document``, load it, return the (one-line) GaitFileError message."""
    path = write(tmp_path / "gait.json", document)
    with pytest.raises(GaitFileError) as info:
        load_gait_file(path)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    return message


def good_document() -> dict[str, Any]:
    return json.loads(json.dumps(gait_to_dict(matrix_gait(), name="test")))


# ------------------------------------------------------------------ round trips
@pytest.mark.parametrize("name", list(GAITS))
def test_save_load_round_trip_exact(tmp_path: Path, name: str) -> None:
    gait = example(name)
    path = save_gait(gait, tmp_path / f"{name}.json", name=name, meta={"seed": 3})
    loaded = load_gait_file(path)
    assert loaded == gait
    np.testing.assert_array_equal(loaded.to_matrix(32).table, gait.to_matrix(32).table)
    document = json.loads(path.read_text())
    assert document["format"] == "evogait-gait"
    assert document["format_version"] == 1
    assert document["representation"] == name
    assert document["name"] == name
    assert document["meta"] == {"seed": 3}
    assert document["hold"] == {"1": 333.5, "2": 690.0}
    assert gait_from_dict(document) == gait


def test_original_round_trip_and_load_gait(tmp_path: Path) -> None:
    gait = original_gait()
    path = save_gait(gait, tmp_path / "original.json", name="original")
    assert load_gait(str(path)) == gait
    assert load_gait(path) == gait
    assert load_gait("original") == gait
    document = json.loads(path.read_text())
    assert document["params"]["basis"] == "x"
    assert document["params"]["domain"] == [1.0, 14.7]


def test_load_gait_unknown_spec(tmp_path: Path) -> None:
    with pytest.raises(GaitFileError, match="not a built-in gait"):
        load_gait(str(tmp_path / "nope.json"))


# ---------------------------------------------------------- rejected inputs
def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "missing.json"
    with pytest.raises(GaitFileError, match="cannot read") as info:
        load_gait_file(path)
    assert str(path) in str(info.value)


def test_unreadable_file(tmp_path: Path) -> None:
    with pytest.raises(GaitFileError, match="cannot read"):
        load_gait_file(tmp_path)  # a folder, not a file


def test_not_json(tmp_path: Path) -> None:
    assert "not valid JSON" in load_error(tmp_path, '{"format": "evogait-gait",')


def test_not_an_object(tmp_path: Path) -> None:
    assert "expected a JSON object" in load_error(tmp_path, "[1, 2]")


def test_wrong_format(tmp_path: Path) -> None:
    document = good_document() | {"format": "other-gait"}
    assert "format is 'other-gait'" in load_error(tmp_path, document)


@pytest.mark.parametrize("version", [2, 0, "1", 1.0, True])
def test_unsupported_format_version(tmp_path: Path, version: Any) -> None:
    document = good_document() | {"format_version": version}
    assert "unsupported format_version" in load_error(tmp_path, document)


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_nan_or_infinity_rejected(tmp_path: Path, token: str) -> None:
    text = json.dumps(good_document()).replace("1.5", token, 1)  # period_s
    assert token in text
    assert "finite" in load_error(tmp_path, text)


def test_nan_in_params_rejected(tmp_path: Path) -> None:
    document = good_document()
    document["params"]["table"][3][2] = float("nan")
    text = json.dumps(document)  # Python writes NaN unless told not to
    assert "NaN" in load_error(tmp_path, text)
    with pytest.raises(GaitFileError, match=r"params\[table\]\[3\]\[2\] is NaN"):
        gait_from_dict(document)


def test_unknown_representation(tmp_path: Path) -> None:
    document = good_document() | {"representation": "spline"}
    assert "unknown representation 'spline'" in load_error(tmp_path, document)


def test_unknown_units(tmp_path: Path) -> None:
    document = good_document() | {"units": "ticks"}
    assert "unknown units 'ticks'" in load_error(tmp_path, document)


@pytest.mark.parametrize("period", [0, -1.5])
def test_non_positive_period(tmp_path: Path, period: float) -> None:
    document = good_document() | {"period_s": period}
    assert "period_s must be positive" in load_error(tmp_path, document)


def test_period_wrong_type(tmp_path: Path) -> None:
    document = good_document() | {"period_s": "1.5"}
    assert "period_s must be a number" in load_error(tmp_path, document)


def test_motor_ids_not_unique(tmp_path: Path) -> None:
    document = good_document()
    document["motor_ids"][1] = 9
    assert "motor_ids are not unique" in load_error(tmp_path, document)


@pytest.mark.parametrize("bad_id", [0, 19])
def test_motor_ids_out_of_range(tmp_path: Path, bad_id: int) -> None:
    document = good_document()
    document["motor_ids"][0] = bad_id
    assert f"servo ID {bad_id} is outside 1..18" in load_error(tmp_path, document)


def test_motor_ids_wrong_type(tmp_path: Path) -> None:
    document = good_document()
    document["motor_ids"][0] = "9"
    assert "motor_ids must be a list of integers" in load_error(tmp_path, document)


def test_hold_overlaps_motor_ids(tmp_path: Path) -> None:
    document = good_document()
    document["hold"]["9"] = 500.0
    assert "hold ID 9 is also in motor_ids" in load_error(tmp_path, document)


def test_hold_bad_key(tmp_path: Path) -> None:
    document = good_document()
    document["hold"]["left_arm"] = 500.0
    assert "hold key 'left_arm' is not a servo ID" in load_error(tmp_path, document)


def test_wrong_number_of_motors(tmp_path: Path) -> None:
    document = good_document()
    document["params"]["table"].pop()
    message = load_error(tmp_path, document)
    assert "wrong number of motors" in message
    assert "9 rows" in message
    assert "10 motors" in message


def test_polynomial_order_above_14(tmp_path: Path) -> None:
    document = json.loads(json.dumps(gait_to_dict(example("polynomial"))))
    document["params"]["coefficients"][4] = [0.0] * 15 + [500.0]
    message = load_error(tmp_path, document)
    assert "motor 13 has order 15" in message


def test_missing_key(tmp_path: Path) -> None:
    document = good_document()
    del document["period_s"]
    assert "missing key(s) ['period_s']" in load_error(tmp_path, document)


def test_extra_key(tmp_path: Path) -> None:
    document = good_document() | {"speed": 3}
    assert "unknown key(s) ['speed']" in load_error(tmp_path, document)


def test_missing_params_key(tmp_path: Path) -> None:
    document = json.loads(json.dumps(gait_to_dict(example("sinusoid"))))
    del document["params"]["c"]
    assert "params is missing key(s) ['c']" in load_error(tmp_path, document)


def test_extra_params_key(tmp_path: Path) -> None:
    document = good_document()
    document["params"]["speed"] = [1.0]
    assert "params has unknown key(s) ['speed']" in load_error(tmp_path, document)


def test_params_wrong_type(tmp_path: Path) -> None:
    document = good_document()
    document["params"]["table"][2][1] = "500"
    assert "params.table[2][1] must be a number" in load_error(tmp_path, document)


def test_ragged_table(tmp_path: Path) -> None:
    document = good_document()
    document["params"]["table"][2].append(500.0)
    assert "rows have different lengths" in load_error(tmp_path, document)


def test_meta_wrong_type(tmp_path: Path) -> None:
    document = good_document() | {"meta": [1, 2]}
    assert "meta must be an object" in load_error(tmp_path, document)


def test_matrix_value_outside_servo_range(tmp_path: Path) -> None:
    document = good_document()
    document["params"]["table"][3][5] = 1100.0  # motor 12, timestamp 5
    message = load_error(tmp_path, document)
    assert "motor 12" in message
    assert "timestamp 5 of 8" in message
    assert "servo range" in message


def test_function_value_outside_servo_range(tmp_path: Path) -> None:
    document = json.loads(json.dumps(gait_to_dict(example("sinusoid"))))
    document["params"]["a"][6] = 600.0  # motor 15 swings past tick 0 and 1023
    message = load_error(tmp_path, document)
    assert "motor 15" in message
    assert "phase" in message


def test_radian_value_outside_servo_range(tmp_path: Path) -> None:
    gait = MatrixGait(table=[[0.0, 2.7]], motor_ids=(9,), units="rad")  # > 2.62 rad
    document = json.loads(json.dumps(gait_to_dict(gait)))
    message = load_error(tmp_path, document)
    assert "motor 9" in message
    assert "timestamp 1 of 2" in message


def test_hold_value_outside_servo_range(tmp_path: Path) -> None:
    document = good_document()
    document["hold"]["2"] = 2000.0
    assert "hold value 2000 ax12 of motor 2" in load_error(tmp_path, document)


# ------------------------------------------------------------- atomic saves
def _old_file(tmp_path: Path) -> tuple[Path, bytes]:
    path = save_gait(matrix_gait(), tmp_path / "gait.json")
    return path, path.read_bytes()


def _assert_untouched(path: Path, old: bytes) -> None:
    assert path.read_bytes() == old
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no temp files


def test_failed_save_out_of_range_keeps_old_file(tmp_path: Path) -> None:
    path, old = _old_file(tmp_path)
    bad = SinusoidGait(a=[900.0], b=[1], c=[0.0], d=[512.0], motor_ids=(9,))
    with pytest.raises(GaitFileError, match="motor 9 leaves the servo range"):
        save_gait(bad, path)
    _assert_untouched(path, old)


@pytest.mark.parametrize("meta", [{"score": float("nan")}, {"rng": object()}])
def test_failed_save_bad_meta_keeps_old_file(tmp_path: Path, meta: Any) -> None:
    path, old = _old_file(tmp_path)
    with pytest.raises(GaitFileError, match="cannot encode gait"):
        save_gait(matrix_gait(), path, meta=meta)
    _assert_untouched(path, old)


def test_failed_rename_keeps_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path, old = _old_file(tmp_path)

    def fail_replace(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail_replace)
    with pytest.raises(OSError, match="disk full"):
        save_gait(original_gait(), path)
    _assert_untouched(path, old)


def test_saved_file_is_readable_json(tmp_path: Path) -> None:
    path = save_gait(PolynomialGait.from_matrix(matrix_gait(16)), tmp_path / "p.json")
    text = path.read_text()
    assert text.endswith("}\n")
    assert "NaN" not in text
    assert json.loads(text)["motor_ids"] == list(GAIT_IDS)


# ------------------------------------------------ NaN targets and domain bounds
def _fourier_document(a: float, b: float, num_harmonics: int = 10) -> dict[str, Any]:
    gait = FourierGait(d=[512.0], a=[[0.0]], b=[[0.0]], motor_ids=(9,))
    document = json.loads(json.dumps(gait_to_dict(gait)))
    document["params"]["a"] = [[a] * num_harmonics]
    document["params"]["b"] = [[b] * num_harmonics]
    return document


def test_targets_that_overflow_to_nan_are_refused(tmp_path: Path) -> None:
    # Every parameter is finite, but the sums overflow: +inf + -inf = NaN at most phases,
    # which no "value < lo or value > hi" comparison would catch.
    document = _fourier_document(1e308, -1e308)
    gait = FourierGait.from_params(document["params"], motor_ids=(9,))
    with np.errstate(all="ignore"):
        assert np.isnan(gait.values(np.arange(512) / 512)).any()
    message = load_error(tmp_path, document)
    assert "motor 9 has no finite target" in message
    assert servo_range_problem(gait) is not None


def test_huge_sinusoid_frequency_is_refused(tmp_path: Path) -> None:
    document = json.loads(json.dumps(gait_to_dict(example("sinusoid"))))
    document["params"]["b"][0] = 1e308  # sin(1e308 * 2 pi s) is NaN
    assert f"at most {MAX_HARMONICS} oscillations" in load_error(tmp_path, document)


def test_nan_compares_its_way_past_no_range_check() -> None:
    from evogait.gait.file import _outside

    ids = np.array([9, 10])
    assert _outside(np.array([[500.0], [500.0]]), ids, "ax12") is None
    bad = _outside(np.array([[500.0], [np.nan]]), ids, "ax12")
    assert bad is not None and bad[:2] == (1, 0)


@pytest.mark.parametrize("period", [1e9, 1e308, 600.1, 0.007, 1e-300])
def test_period_outside_the_domain(tmp_path: Path, period: float) -> None:
    document = good_document() | {"period_s": period}
    assert "is outside 0.008..600 s" in load_error(tmp_path, document)


@pytest.mark.parametrize("period", [MIN_PERIOD_S, MAX_PERIOD_S])
def test_period_bounds_are_inclusive(tmp_path: Path, period: float) -> None:
    assert load_gait_file(write(tmp_path / "g.json", good_document() | {"period_s": period}))


@pytest.mark.parametrize("key", ["period_s", "motor_ids", "hold"])
def test_integers_of_400_digits(tmp_path: Path, key: str) -> None:
    document = good_document()
    if key == "period_s":
        document["period_s"] = 10**400
    elif key == "motor_ids":
        document["motor_ids"][0] = 10**400
    else:
        document["hold"]["1"] = -(10**400)
    assert "<integer of 401 digits>" in load_error(tmp_path, document)


def test_integer_beyond_4300_digits(tmp_path: Path) -> None:
    text = json.dumps(good_document()).replace("1.5", "9" * 5000, 1)
    assert "more than 4300 digits" in load_error(tmp_path, text)


def test_a_million_motor_ids_is_refused_quickly(tmp_path: Path) -> None:
    document = good_document()
    document["motor_ids"] = [9] * 1_000_000
    start = time.process_time()  # CPU time: a busy machine does not stretch it
    assert "more than" in load_error(tmp_path, document)
    with pytest.raises(ValueError, match="the robot has 18"):
        MatrixGait(table=[[500.0]] * 100_000, motor_ids=[9] * 100_000)
    assert time.process_time() - start < 1.0


def test_deep_nesting_is_refused(tmp_path: Path) -> None:
    assert "nested too deeply" in load_error(tmp_path, "[" * 100_000 + "]" * 100_000)
    text = json.dumps(good_document() | {"meta": {"x": "DEEP"}}).replace(
        '"DEEP"', "[" * 500 + "]" * 500
    )
    assert "meta[x]" in load_error(tmp_path, text)


def test_too_many_timestamps_or_harmonics(tmp_path: Path) -> None:
    document = good_document()
    document["motor_ids"] = [9]
    document["params"]["table"] = [[500.0] * (MAX_TIMESTAMPS + 1)]
    assert f"at most {MAX_TIMESTAMPS}" in load_error(tmp_path, document)
    document = _fourier_document(0.0, 0.0, num_harmonics=MAX_HARMONICS + 1)
    assert f"at most {MAX_HARMONICS}" in load_error(tmp_path, document)


def test_oversized_non_utf8_and_special_files(tmp_path: Path) -> None:
    big = tmp_path / "big.json"
    big.write_text(" " * (MAX_FILE_BYTES + 1))
    with pytest.raises(GaitFileError, match="at most"):
        load_gait_file(big)
    binary = tmp_path / "latin1.json"
    text = json.dumps(good_document() | {"name": "é"}, ensure_ascii=False)
    binary.write_bytes(text.encode("latin-1"))
    with pytest.raises(GaitFileError, match="not UTF-8"):
        load_gait_file(binary)
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)  # reading it would block forever
    with pytest.raises(GaitFileError, match="not a regular file"):
        load_gait(str(fifo))
    with pytest.raises(GaitFileError, match="no such gait file"):
        load_gait("a\x00b.json")


def test_utf8_bom_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(good_document()).encode())
    assert load_gait_file(path) == matrix_gait()
