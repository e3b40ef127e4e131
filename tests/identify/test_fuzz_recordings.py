"""Hostile recordings: fuzzed recording files, in the style of tests/test_fuzz_inputs.py.

Each file either loads to a recording of finite, bounded arrays whose replay is cut
into segments or refused in one line, or is refused with one line (RecordingError, an
InputError); ``evogait identify BAD.json`` exits 2 with one stderr line and writes
nothing. Never a traceback, a hang or a partial output file.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import event, given
from hypothesis import strategies as st

from evogait.cli import main
from evogait.errors import InputError
from evogait.identify.replay import segments
from evogait.recording import (
    FORMAT,
    FORMAT_VERSION,
    SLOPES,
    Recording,
    RecordingError,
    load_recording,
    recording_to_dict,
)
from fuzzing import (
    GENERIC_SCALARS,
    assert_one_line,
    fuzz_settings,
    hostile_values,
    json_text,
    mutations,
)

# The bounds of a loaded recording (evogait.recording), stated here as numbers.
MAX_TIME_S = 86_400.0  # s from the first goal: a day
TICKS_MAX = 1023  # goal and present position
SIGNED_MAX = 1023  # present speed and load: 10-bit magnitude, a direction bit
VOLTAGE_MAX_V = 25.5  # one byte of tenths of a volt
MASS_RANGE_KG = (0.1, 10.0)

FUZZ = fuzz_settings(200)
# Placeholders replaced in the JSON text (cheap to draw, copy and mutate).
BIG_TEXT = {
    "__DEEP__": "[" * 100_000 + "]" * 100_000,  # nested 100,000 deep
    "__DEEP_ROW__": "[" * 30 + "0.5" + "]" * 30,  # nested 30 deep, within the JSON reader
    "__ROWS__": "[" + "[0.5], " * 19_999 + "[0.5]]",  # 20,000 rows
    "__DIGITS__": "9" * 4000,  # a 4,000-digit integer (Python reads up to 4,300)
}
SPECIAL = [
    None, True, False, "", "9", "NaN", [], {}, 0, -1, 0.5, 19, 32, 1023, 1024, 1e308, -1e308,
    1e-300, 2**63, 10**400, -(10**400), 1e9, 86_400.0, float("nan"), float("inf"),
    -float("inf"), [[1e308]], [[None]], [[0.5, 0.5]], [1, 2], [9, 9], list(range(1, 19)),
    {"format": FORMAT}, *BIG_TEXT,
]  # fmt: skip
GENERIC = [
    *GENERIC_SCALARS,
    st.lists(st.integers(-2, 1030), max_size=8),
    st.lists(st.lists(st.floats(-1, 2000), max_size=3), max_size=4),
]
EXTRA_KEYS = ["extra", "speed", "mass_kg", ""]
JSON = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=4),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner),
    max_leaves=12,
)


# -------------------------------------------------------------- documents
@st.composite
def valid_recordings(draw: st.DrawFn) -> dict[str, Any]:
    """A small valid recording document: a few servos, rows and samples, within 3 s."""
    ids = draw(st.permutations(range(1, 19)))
    servo_ids = ids[: draw(st.integers(1, 4))]
    sampled_ids = ids[: draw(st.integers(1, 3))]
    g, s, k = draw(st.integers(1, 5)), draw(st.integers(1, 5)), len(sampled_ids)
    times = st.floats(0.0, 3.0)
    goal_t = sorted(draw(st.lists(times, min_size=g, max_size=g)))
    sample_t = sorted(draw(st.lists(times, min_size=s * k, max_size=s * k)))
    tick = st.integers(0, TICKS_MAX)
    signed = st.integers(-SIGNED_MAX, SIGNED_MAX)
    volts = st.one_of(st.none(), st.floats(0.0, VOLTAGE_MAX_V))

    def table(cell: st.SearchStrategy, rows: int, cols: int) -> list[list[Any]]:
        return [[draw(cell) for _ in range(cols)] for _ in range(rows)]

    optional = st.booleans()
    doc = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "robot": "bioloid-a",
        "kind": draw(st.sampled_from(["gait", "step"])),
        "servo_ids": list(servo_ids),
        "sampled_ids": list(sampled_ids),
        "goal_t_s": goal_t,
        "goal_ticks": table(tick, g, len(servo_ids)),
        "goal_slope": [draw(st.sampled_from(SLOPES)) for _ in range(g)],
        "sample_t_s": [sample_t[i * k : (i + 1) * k] for i in range(s)],
        "position_ticks": table(tick, s, k),
        "speed": table(signed, s, k) if draw(optional) else None,
        "load": table(signed, s, k) if draw(optional) else None,
        "voltage_v": table(volts, s, k) if draw(optional) else None,
        "mass_kg": draw(st.one_of(st.none(), st.floats(*MASS_RANGE_KG))),
        "calibration": {"robot": "bioloid-a"},
        "settings": {"cycles": draw(st.integers(0, 5)), "rate_hz": draw(st.floats(0, 500))},
    }
    return json.loads(json.dumps(doc))


HOSTILE = hostile_values(SPECIAL, GENERIC)


def _is_number_at(document: Any, path: tuple) -> bool:
    value = document
    for key in path:
        value = value[key]
    return isinstance(value, int | float) and not isinstance(value, bool)


def mutated(documents: st.SearchStrategy) -> st.SearchStrategy:
    """Documents with 1-3 mutations: a value replaced by a hostile one, a key deleted or added.

    Half the time the path is a number's: most of a recording is numbers in arrays.
    """
    return mutations(documents, HOSTILE, EXTRA_KEYS, replace_weight=3, favoured=_is_number_at)


@st.composite
def random_documents(draw: st.DrawFn) -> Any:
    """Random JSON, half of it dressed as a recording (so the reader looks further in)."""
    body = draw(JSON)
    if draw(st.booleans()) and isinstance(body, dict):
        body = {**body, "format": FORMAT, "format_version": FORMAT_VERSION}
    return body


DOCUMENTS = st.one_of(mutated(valid_recordings()), mutated(valid_recordings()), random_documents())


def _text(document: Any) -> str:
    return json_text(document, BIG_TEXT)  # NaN / Infinity written as JSON extensions


# ---------------------------------------------------------------- checks
def _check_loaded(rec: Recording) -> None:
    """Finite, bounded arrays of the right kinds; the document is written back as is."""
    for name in ("goal_t_s", "sample_t_s"):
        arr = getattr(rec, name)
        assert arr.dtype == float and np.isfinite(arr).all()
        assert (arr >= 0).all() and (arr <= MAX_TIME_S).all()
    for name, lo, hi in (
        ("goal_ticks", 0, TICKS_MAX),
        ("position_ticks", 0, TICKS_MAX),
        ("speed", -SIGNED_MAX, SIGNED_MAX),
        ("load", -SIGNED_MAX, SIGNED_MAX),
    ):
        arr = getattr(rec, name)
        if arr is not None:
            assert arr.dtype.kind == "i" and (arr >= lo).all() and (arr <= hi).all()
    assert set(rec.goal_slope.tolist()) <= set(SLOPES)
    if rec.voltage_v is not None:
        v = rec.voltage_v[~np.isnan(rec.voltage_v)]
        assert (v >= 0).all() and (v <= VOLTAGE_MAX_V).all()
    assert rec.mass_kg is None or MASS_RANGE_KG[0] <= rec.mass_kg <= MASS_RANGE_KG[1]
    json.dumps(recording_to_dict(rec), allow_nan=False)  # save_recording can write it back


def _load(path: Path) -> Recording | None:
    """The recording, or None after checking its refusal is one line naming the file."""
    try:
        rec = load_recording(path)
    except RecordingError as exc:
        assert isinstance(exc, InputError)
        assert_one_line(str(exc), start=str(path), shorter_than=600)
        return None
    _check_loaded(rec)
    return rec


@FUZZ
@given(document=DOCUMENTS)
def test_fuzzed_recordings_load_or_give_one_line(document: Any) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rec.json"
        path.write_text(_text(document))
        start = time.monotonic()
        rec = _load(path)
        if rec is None:
            event("refused")
        else:
            try:
                segs = segments(rec)
            except RecordingError as exc:
                event("loaded, replay refused")
                assert_one_line(str(exc), shorter_than=600)
            else:
                event("loaded")
                assert segs and all(np.isfinite(s.sample_t_s).all() for s in segs)
        assert time.monotonic() - start < 2.0


@FUZZ
@given(document=valid_recordings())
def test_valid_recordings_load(document: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rec.json"
        path.write_text(_text(document))
        rec = load_recording(path)
        _check_loaded(rec)
        assert recording_to_dict(rec)["goal_ticks"] == document["goal_ticks"]


@fuzz_settings(25, fixtures=True)
@given(document=DOCUMENTS)
def test_fuzzed_recordings_through_identify(capsys, document: Any) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rec.json"
        path.write_text(_text(document))
        rec = _load(path)
        if rec is not None:
            try:
                segments(rec)
                return  # replayable: fitting it is the slow tests' job
            except RecordingError:
                pass
        event("refused")
        out = Path(tmp) / "robot.toml"
        capsys.readouterr()
        start = time.monotonic()
        code = main(["identify", str(path), "--out", str(out), "--max-evals", "1"])
        elapsed = time.monotonic() - start
        stdout, stderr = capsys.readouterr()
        lines = stderr.strip().splitlines()
        assert code == 2, stderr
        assert stdout == "" and not out.exists()
        assert len(lines) == 1 and lines[0].startswith("evogait: error: "), stderr
        assert "Traceback" not in stderr and elapsed < 2.0
