"""Hostile robot files (``--robot FILE.toml``): fuzzed, mutated and random TOML.

Each file either loads to a robot whose every override is finite and inside its
``BOUNDS`` (and whose provenance writes back to a file that reads the same), or is
refused with one line (RobotFileError, an InputError; exit 2 and one stderr line from the
CLI); never another exception, a traceback or a hang.
"""

from __future__ import annotations

import copy
import datetime as dt
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from evogait.cli import main
from evogait.errors import InputError
from evogait.robot import ROBOTS
from evogait.robot.file import (
    BOUNDS,
    MAX_MADE_BY_DEPTH,
    MAX_ROBOT_FILE_BYTES,
    RobotFile,
    RobotFileError,
    dumps_robot_file,
    load_robot_file,
)
from evogait.robot.params import STIFFNESS_BY_SLOPE_NM_PER_RAD
from fuzzing import (
    GENERIC_SCALARS,
    assert_one_line,
    fuzz_settings,
    hostile_values,
    mutations,
    toml_number,
)

FUZZ = fuzz_settings(150)
SLOPES = sorted(STIFFNESS_BY_SLOPE_NM_PER_RAD)
# Placeholders replaced in the TOML text (cheap to draw, copy and mutate).
BIG_TEXT = {
    "__DEEP_ARRAY__": "[" * 5000 + "]" * 5000,  # an inline array nested 5,000 deep
    "__DIGITS__": "9" * 5000,  # an integer of 5,000 digits
    "__LONG__": '"' + "x" * 70_000 + '"',  # a string over MAX_TEXT_CHARS
}
DEEP_TABLE = "__DEEP_TABLE__"  # a key: [made_by.a.a....] 3,000 tables deep


# ------------------------------------------------------------------ valid files
def _in_bounds(table: str, key: str) -> st.SearchStrategy:
    lo, hi = BOUNDS[table][key]  # type: ignore[misc]
    if isinstance(lo, int) and isinstance(hi, int):
        return st.integers(lo, hi)
    return st.floats(lo, hi)


@st.composite
def provenance(draw: st.DrawFn, depth: int = 0) -> Any:
    """A small [made_by] value: what identify writes, and the rest TOML holds."""
    leaves = st.one_of(
        st.floats(allow_nan=False, allow_infinity=False),
        st.integers(-(2**63), 2**63 - 1),
        st.booleans(),
        st.text(max_size=8),
        st.datetimes(max_value=dt.datetime(9999, 1, 1)).map(lambda d: d.replace(microsecond=0)),
    )
    if depth >= 3 or draw(st.booleans()):
        return draw(leaves)
    if draw(st.booleans()):
        return [draw(provenance(depth + 1)) for _ in range(draw(st.integers(0, 3)))]
    keys = st.text("abc_ -.", min_size=1, max_size=4)
    return {draw(keys): draw(provenance(depth + 1)) for _ in range(draw(st.integers(0, 3)))}


@st.composite
def valid_robot_files(draw: st.DrawFn) -> dict[str, Any]:
    """A valid robot file: a few in-bounds overrides of each table and some provenance."""
    servo: dict[str, Any] = {}
    for key in draw(st.sets(st.sampled_from(sorted(k for k, b in BOUNDS["servo"].items() if b)))):
        if key == "joint_slopes":
            ids = draw(st.lists(st.integers(1, 18), unique=True, max_size=4))
            servo[key] = [[i, draw(st.sampled_from(SLOPES))] for i in ids]
        else:
            servo[key] = draw(_in_bounds("servo", key))
    if draw(st.booleans()):
        servo["compliance_slope"] = draw(st.sampled_from(SLOPES))
    if draw(st.booleans()):
        servo["quantise_goals"] = draw(st.booleans())
    body: dict[str, Any] = {}
    for key in draw(st.sets(st.sampled_from(sorted(BOUNDS["body"])))):
        lo, hi = BOUNDS["body"][key]  # type: ignore[misc]
        n = {"torso_com_offset_m": 3, "floor_tilt_rad": 2}.get(key)
        value = st.floats(lo, hi)
        body[key] = draw(value) if n is None else [draw(value) for _ in range(n)]
    made_by = draw(
        st.dictionaries(st.text("xyz", min_size=1, max_size=3), provenance(), max_size=3)
    )
    document: dict[str, Any] = {"robot": draw(st.sampled_from(sorted(ROBOTS)))}
    if draw(st.booleans()):
        document["name"] = draw(st.text(min_size=1, max_size=20))
    return {**document, "servo": servo, "body": body, "made_by": made_by}


# ------------------------------------------------------------------- mutations
SPECIAL = [
    None, True, False, "", "1", math.nan, math.inf, -math.inf, 1e308, -1e308, -1, 0, 99,
    2**63, 10**30, *BIG_TEXT, [], {}, [[99, 32]], [[1, 32], [1, 64]], [[0, 32]], [[3, 33]],
    [1.5, 32], [[True, 32]], {"a": {"b": math.nan}}, [[1] * 3] * 3,
]  # fmt: skip
GENERIC = [
    *GENERIC_SCALARS,
    st.lists(st.integers(-2, 300), max_size=6),
]
EXTRA_KEYS = [
    "on_stand", "mass_kg", "moving_speed", "sim_dt", "servo", "disturbance", "name",
    "joint_slopes", "colour", "", "9", DEEP_TABLE,
]  # fmt: skip


HOSTILE = hostile_values(SPECIAL, GENERIC)


@st.composite
def mutated(draw: st.DrawFn, documents: st.SearchStrategy) -> Any:
    """A document with 1-3 mutations (a value replaced, a key deleted or added; never the
    whole document), and one time in six provenance nested at or past the bound."""
    document = draw(mutations(documents, HOSTILE, EXTRA_KEYS, replace_root_one_in=None))
    if draw(st.integers(0, 5)) == 0:  # provenance nested past the bound
        depth = draw(st.sampled_from([MAX_MADE_BY_DEPTH, MAX_MADE_BY_DEPTH + 1, 3000]))
        document.setdefault("made_by", {})
        if isinstance(document["made_by"], dict):
            document["made_by"][DEEP_TABLE] = depth
    return document


# ------------------------------------------------------------------ TOML writer
def _string(text: str) -> str:
    """A TOML basic string (JSON's escapes would split a non-BMP character in two)."""
    body = "".join(
        "\\" + c if c in '"\\' else f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c
        for c in text
    )
    return f'"{body}"'


def _key(key: Any) -> str:
    return _string(str(key))


def _value(value: Any) -> str:
    if isinstance(value, bool | int | float):
        return toml_number(value)
    if isinstance(value, str):
        return BIG_TEXT.get(value, _string(value))
    if isinstance(value, dt.datetime):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    return '""'  # None has no TOML form


def _toml(document: Any) -> str:
    """The document as TOML: top-level keys, then each table as [table] with inline values;
    a DEEP_TABLE key in [made_by] becomes a header that many tables deep."""
    if not isinstance(document, dict):
        return f"value = {_value(document)}\n"
    lines, tables = [], []
    for key, value in document.items():
        if isinstance(value, dict) and value and key in ("servo", "body", "made_by"):
            tables.append((key, value))
        else:
            lines.append(f"{_key(key)} = {_value(value)}")
    for header, table in tables:
        deep = table.get(DEEP_TABLE) if header == "made_by" else None
        lines.append(f"[{header}]")
        lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items() if k != DEEP_TABLE]
        if isinstance(deep, int) and not isinstance(deep, bool) and 0 < deep <= 5000:
            lines += [f"[{header}" + ".a" * deep + "]", "v = 1"]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------- checks
def _check_loaded(rf: RobotFile) -> None:
    """Every override finite and inside its bounds; the file writes back and reads the same."""
    for table in ("servo", "body"):
        for key, value in getattr(rf, table).items():
            numbers = [x for v in (value if isinstance(value, tuple) else (value,))
                       for x in (v if isinstance(v, tuple) else (v,))]  # fmt: skip
            bounds = BOUNDS[table].get(key)
            for x in numbers:
                assert math.isfinite(x), (key, value)
                if bounds is not None:
                    assert bounds[0] <= x <= bounds[1], (key, value)
    assert "on_stand" not in rf.body
    ids = [i for i, _ in rf.servo.get("joint_slopes", ())]
    assert len(ids) == len(set(ids)) and all(1 <= i <= 18 for i in ids)
    params = rf.params(0.58)
    assert not params.on_stand
    text = dumps_robot_file(rf)
    assert len(text.encode()) <= MAX_ROBOT_FILE_BYTES
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "again.toml"
        path.write_text(text)
        assert load_robot_file(path) == rf


def _load(text: str) -> tuple[RobotFile | None, str | None]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.toml"
        path.write_text(text)
        start = time.monotonic()
        try:
            rf = load_robot_file(path)
        except RobotFileError as exc:
            message = str(exc)
            assert isinstance(exc, InputError)
            assert_one_line(message, start=str(path), shorter_than=600)
            return None, message
        finally:
            assert time.monotonic() - start < 2.0
        return rf, None


@FUZZ
@given(document=valid_robot_files())
def test_valid_robot_files_load(document: dict) -> None:
    rf, message = _load(_toml(document))
    assert message is None, message
    _check_loaded(rf)


@FUZZ
@given(document=mutated(valid_robot_files()))
def test_mutated_robot_files_load_in_bounds_or_give_one_line(document: Any) -> None:
    rf, _ = _load(_toml(document))
    event("refused" if rf is None else "loaded")
    if rf is not None:
        _check_loaded(rf)


@settings(FUZZ, max_examples=200)
@given(
    text=st.one_of(st.text(max_size=200), st.text("[]{}=\"'.,\n abc1_-+einf", max_size=80)),
    prefix=st.sampled_from(["", 'robot = "bioloid-a"\n', 'robot = "bioloid-a"\n[made_by]\n']),
)
def test_random_toml_loads_or_gives_one_line(text: str, prefix: str) -> None:
    rf, _ = _load(prefix + text)
    event("refused" if rf is None else "loaded")
    if rf is not None:
        _check_loaded(rf)


# ------------------------------------------------------------- the CLI, end to end
BAD_FILES = {
    "on_stand": {"robot": "bioloid-a", "body": {"on_stand": True}},
    "servo_99": {"robot": "bioloid-a", "servo": {"joint_slopes": [[99, 32]]}},
    "servo_twice": {"robot": "bioloid-a", "servo": {"joint_slopes": [[7, 32], [7, 16]]}},
    "latency_nan": {"robot": "bioloid-a", "servo": {"latency_s": math.nan}},
    "stall_1e308": {"robot": "bioloid-a", "servo": {"stall_torque_nm": 1e308}},
    "punch_huge": {"robot": "bioloid-a", "servo": {"punch": 10**30}},
    "friction_negative": {"robot": "bioloid-a", "body": {"floor_friction": -1}},
    "tilt_string": {"robot": "bioloid-a", "body": {"floor_tilt_rad": "0.1"}},
    "digits_5000": {"robot": "bioloid-a", "servo": {"punch": "__DIGITS__"}},
    "array_5000_deep": {"robot": "bioloid-a", "made_by": {"x": "__DEEP_ARRAY__"}},
    "tables_3000_deep": {"robot": "bioloid-a", "made_by": {"x": 1, DEEP_TABLE: 3000}},
    "made_by_inf": {"robot": "bioloid-a", "made_by": {"fit": {"rms": math.inf}}},
    "made_by_long": {"robot": "bioloid-a", "made_by": {"note": "__LONG__"}},
    "unknown_key": {"robot": "bioloid-a", "colour": "red"},
    "not_a_robot": {"robot": 3},
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_model_refuses_a_bad_robot_file_in_one_line(tmp_path, capsys, name):
    path = tmp_path / "bad.toml"
    path.write_text(_toml(copy.deepcopy(BAD_FILES[name])))
    capsys.readouterr()
    start = time.monotonic()
    code = main(["model", "--robot", str(path)])
    out, err = capsys.readouterr()
    assert code == 2 and out == "", err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("evogait: error: ") and str(path) in err
    assert "Traceback" not in err and time.monotonic() - start < 2.0
