"""Hostile ranges files (``robustness --ranges FILE``): fuzzed, mutated and random.

Each file either loads to ranges whose every end is finite, ordered and inside its
``BOUNDS`` (slopes: distinct AX-12 steps), or is refused with one line (RangesError, an
InputError; exit 2 and one stderr line from the CLI); never another exception or a hang.
"""

from __future__ import annotations

import copy
import json
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from evogait.cli import main
from evogait.errors import InputError
from evogait.robust.config import (
    BOUNDS,
    COMPLIANCE_SLOPES,
    PARAMETERS,
    RandomiseConfig,
    RangesError,
    load_ranges,
)
from fuzzing import (
    GENERIC_SCALARS,
    assert_one_line,
    fuzz_settings,
    hostile_values,
    mutations,
    toml_number,
)

FUZZ = fuzz_settings(200)
# Placeholders replaced in the file's text (cheap to draw, copy and mutate).
BIG_TEXT = {
    "__DEEP__": "[" * 5000 + "]" * 5000,  # nested 5,000 deep (TOML and JSON)
    "__DIGITS__": "9" * 5000,  # an integer of 5,000 digits
    "__MANY__": "[" + "32, " * 9999 + "32]",  # 10,000 slopes
}


@st.composite
def valid_ranges(draw: st.DrawFn) -> dict[str, Any]:
    """A valid [randomise] table: some parameters, each an ordered pair in its bounds."""
    out: dict[str, Any] = {}
    for name in draw(st.sets(st.sampled_from(PARAMETERS))):
        if name == "compliance_slope":
            slopes = draw(st.lists(st.sampled_from(COMPLIANCE_SLOPES), min_size=1, unique=True))
            out[name] = slopes
        else:
            lo, hi = BOUNDS[name]
            pair = sorted(draw(st.lists(st.floats(lo, hi), min_size=2, max_size=2)))
            out[name] = pair
    return {"randomise": out} if draw(st.booleans()) else out


SPECIAL = [
    None, True, False, "", "0.5", math.nan, math.inf, -math.inf, 1e308, -1e308, -1, 0, 99,
    2**63, 10**30, *BIG_TEXT, [], {}, [1.0], [1.2, 1.0], [0.0, 1e308], [math.nan, 1.0],
    [1, 2, 3], [32, 32], [33], [32.0], [[1, 1], [1, 1]], {"lo": 0, "hi": 1},
]  # fmt: skip
GENERIC = [
    *GENERIC_SCALARS,
    st.lists(st.floats(-10, 200), max_size=4),
]
EXTRA_KEYS = ["randomise", "mass", "tilt_deg", "", "9", "x" * 100, *PARAMETERS[:3]]


HOSTILE = hostile_values(SPECIAL, GENERIC)


def mutated() -> st.SearchStrategy:
    """Valid tables with 1-3 mutations: a value replaced, a key deleted or added (the whole
    document replaced one time in ten that the root is drawn for a replacement)."""
    return mutations(valid_ranges(), HOSTILE, EXTRA_KEYS, replace_root_one_in=10)


def _value(value: Any, kind: str) -> str:
    if isinstance(value, str) and value in BIG_TEXT:
        return BIG_TEXT[value]
    if kind == "json":
        if isinstance(value, list):
            return "[" + ", ".join(_value(v, kind) for v in value) + "]"
        if isinstance(value, dict):
            items = (f"{json.dumps(str(k))}: {_value(v, kind)}" for k, v in value.items())
            return "{" + ", ".join(items) + "}"
        return json.dumps(value)  # NaN / Infinity as JSON's extensions
    if isinstance(value, bool | int | float):
        return toml_number(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, list):
        return "[" + ", ".join(_value(v, kind) for v in value) + "]"
    if isinstance(value, dict):
        items = (f"{json.dumps(str(k))} = {_value(v, kind)}" for k, v in value.items())
        return "{" + ", ".join(items) + "}"
    return '""'  # None has no TOML form


def _text(document: Any, kind: str) -> str:
    if kind == "json":
        return _value(document, kind)
    if not isinstance(document, dict):
        return f"value = {_value(document, kind)}\n"
    lines = []
    for key, value in document.items():
        if key == "randomise" and isinstance(value, dict):
            lines.append("[randomise]")
            lines += [f"{json.dumps(str(k))} = {_value(v, kind)}" for k, v in value.items()]
        else:
            lines.insert(0, f"{json.dumps(str(key))} = {_value(value, kind)}")
    return "\n".join(lines) + "\n"


def _check_loaded(cfg: RandomiseConfig) -> None:
    for name in PARAMETERS:
        value = getattr(cfg, name)
        if name == "compliance_slope":
            assert value and len(set(value)) == len(value) and set(value) <= set(COMPLIANCE_SLOPES)
            continue
        lo, hi = value
        assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi, (name, value)
        assert BOUNDS[name][0] <= lo and hi <= BOUNDS[name][1], (name, value)
    data = cfg.model_dump(mode="json")
    json.dumps(data, allow_nan=False)  # a robust run's config.json holds it
    assert RandomiseConfig.model_validate(data) == cfg


def _load(text: str, kind: str) -> RandomiseConfig | None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"ranges.{kind}"
        path.write_text(text)
        start = time.monotonic()
        try:
            return load_ranges(path)
        except RangesError as exc:
            assert isinstance(exc, InputError)
            assert_one_line(str(exc), start=str(path), shorter_than=400)
            return None
        finally:
            assert time.monotonic() - start < 2.0


@FUZZ
@given(document=valid_ranges(), kind=st.sampled_from(["toml", "json"]))
def test_valid_ranges_load(document: dict, kind: str) -> None:
    cfg = _load(_text(document, kind), kind)
    assert cfg is not None
    _check_loaded(cfg)
    table = document.get("randomise", document)
    for name, value in table.items():
        assert list(getattr(cfg, name)) == value


@FUZZ
@given(document=mutated(), kind=st.sampled_from(["toml", "json"]))
def test_mutated_ranges_load_in_bounds_or_give_one_line(document: Any, kind: str) -> None:
    cfg = _load(_text(document, kind), kind)
    event("refused" if cfg is None else "loaded")
    if cfg is not None:
        _check_loaded(cfg)


@FUZZ
@given(
    text=st.one_of(st.text(max_size=120), st.text('[]{}=":.,\n abc1_-+einf', max_size=60)),
    kind=st.sampled_from(["toml", "json"]),
    prefix=st.sampled_from(["", "[randomise]\n", "mass_scale = "]),
)
def test_random_text_loads_or_gives_one_line(text: str, kind: str, prefix: str) -> None:
    cfg = _load(prefix + text, kind)
    event("refused" if cfg is None else "loaded")
    if cfg is not None:
        _check_loaded(cfg)


# ------------------------------------------------------------- the CLI, end to end
BAD_RANGES = {
    "nan": {"floor_friction": [math.nan, 1.0]},
    "inf": {"randomise": {"latency_s": [0.0, math.inf]}},
    "huge": {"mass_scale": [1.0, 1e308]},
    "negative": {"gear_friction_scale": [-1, 1]},
    "reversed": {"stiffness_scale": [1.2, 1.0]},
    "digits_5000": {"mass_scale": [1, "__DIGITS__"]},
    "deep": {"mass_scale": "__DEEP__"},
    "many_slopes": {"compliance_slope": "__MANY__"},
    "slope_twice": {"compliance_slope": [32, 32]},
    "unknown": {"tilt_deg": [0, 1]},
    "long_key": {"k" * 10_000: [0, 1]},
    "string": {"floor_friction": ["0.5", "0.9"]},
}


@pytest.mark.parametrize("kind", ["toml", "json"])
@pytest.mark.parametrize("name", sorted(BAD_RANGES))
def test_robustness_refuses_bad_ranges_in_one_line(tmp_path, capsys, name, kind):
    path = tmp_path / f"bad.{kind}"
    path.write_text(_text(copy.deepcopy(BAD_RANGES[name]), kind))
    capsys.readouterr()
    start = time.monotonic()
    code = main(["robustness", "ready", "--ranges", str(path), "--trials", "1"])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith(f"evogait: error: {path}: ") and len(lines[0]) < 400, err
    assert time.monotonic() - start < 2.0  # refused before any rollout
