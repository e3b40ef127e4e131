"""Hostile inputs: fuzzed gait files and configs, and every extreme input of issue 9.

Each input either loads to a valid object or is refused with one line (GaitFileError /
ConfigError in the library, exit status 2 and one stderr line from the CLI); never a
traceback, a hang or a partial output file.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from evogait.cli import main
from evogait.evolve.config import ConfigError, RunConfig, load_config
from evogait.gait import GAITS, Gait, GaitFileError, gait_to_dict, load_gait, servo_range_problem
from evogait.gait.base import MAX_HARMONICS
from fuzzing import (
    GENERIC_SCALARS,
    assert_one_line,
    fuzz_settings,
    hostile_values,
    json_text,
    mutations,
    toml_number,
)

FUZZ = fuzz_settings(400)
# Placeholders replaced in the JSON text (cheap to draw, copy and mutate).
BIG_TEXT = {
    "__DEEP__": "[" * 100_000 + "]" * 100_000,  # nested 100,000 deep
    "__IDS__": "[" + "9, " * 999_999 + "9]",  # a million motor IDs
    "__ROW__": "[[" + "500.0, " * 19_999 + "500.0]]",  # a 20,000-timestamp table
}
DEEP = "__DEEP__"


# ------------------------------------------------------------- gait documents
@st.composite
def valid_gait_documents(draw: st.DrawFn) -> dict[str, Any]:
    """A valid gait file of any representation, a few motors, in-range targets."""
    num_motors = draw(st.integers(1, 4))
    ids = draw(st.permutations(range(1, 19)))[: num_motors + draw(st.integers(0, 2))]
    motor_ids, held = ids[:num_motors], ids[num_motors:]
    centre = st.floats(300.0, 700.0)
    name = draw(st.sampled_from(sorted(GAITS)))
    common = {
        "motor_ids": tuple(motor_ids),
        "units": "ax12",
        "period_s": draw(st.floats(0.05, 2.0)),
        "hold": {i: draw(centre) for i in held},
    }
    if name == "matrix":
        num_timestamps = draw(st.integers(1, 6))
        table = [[draw(centre) for _ in range(num_timestamps)] for _ in motor_ids]
        gait: Gait = GAITS[name](table=table, **common)
    elif name == "sinusoid":
        rows = [draw(st.tuples(st.floats(0, 50), st.integers(1, 4), centre)) for _ in motor_ids]
        gait = GAITS[name](
            a=[r[0] for r in rows], b=[r[1] for r in rows], c=[0.5] * num_motors,
            d=[r[2] for r in rows], **common,
        )  # fmt: skip
    elif name == "fourier":
        k = draw(st.integers(0, 3))
        small = st.floats(-20, 20)
        gait = GAITS[name](
            d=[draw(centre) for _ in motor_ids],
            a=[[draw(small) for _ in range(k)] for _ in motor_ids],
            b=[[draw(small) for _ in range(k)] for _ in motor_ids],
            **common,
        )
    else:
        coefficients = [[draw(st.floats(-5, 5)), draw(centre)] for _ in motor_ids]
        gait = GAITS[name](coefficients=coefficients, domain=(0.0, 1.0), basis="x", **common)
    return json.loads(json.dumps(gait_to_dict(gait, name="fuzz")))


SPECIAL = [
    None, True, False, "", "9", "NaN", [], {}, 0, -1, 19, 1e308, -1e308, 1e-300, 2**63,
    10**400, -(10**400), *BIG_TEXT, float("nan"),
    float("inf"), -float("inf"), [[1e308] * 10], list(range(1, 19)), [9, 9],
]  # fmt: skip
GENERIC = [
    *GENERIC_SCALARS,
    st.lists(st.integers(-2, 20), max_size=20),
]


EXTRA_KEYS = ["extra", "9", "speed", ""]
HOSTILE = hostile_values(SPECIAL, GENERIC)


def mutated(documents: st.SearchStrategy) -> st.SearchStrategy:
    """Documents with 1-3 mutations: a value replaced by a hostile one, a key deleted or added."""
    return mutations(documents, HOSTILE, EXTRA_KEYS)


def _text(document: Any) -> str:
    return json_text(document, BIG_TEXT)  # NaN / Infinity written as JSON extensions


def _check_loaded_gait(gait: Gait) -> None:
    assert servo_range_problem(gait) is None
    targets = gait.joint_targets(np.linspace(0.0, 2 * gait.period_s, 50))
    assert targets.shape == (50, 18) and np.all(np.isfinite(targets))


@FUZZ
@given(document=mutated(valid_gait_documents()))
def test_fuzzed_gait_files_load_or_give_one_line(document: Any) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gait.json"
        path.write_text(_text(document))
        start = time.process_time()
        try:
            gait = load_gait(str(path))
        except GaitFileError as exc:
            event("refused")
            assert_one_line(str(exc), start=str(path))
        else:
            event("loaded")
            _check_loaded_gait(gait)
        assert time.process_time() - start < 2.0


@FUZZ
@given(document=valid_gait_documents())
def test_valid_gait_files_load(document: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gait.json"
        path.write_text(_text(document))
        _check_loaded_gait(load_gait(str(path)))


# ----------------------------------------------------------- config documents
@st.composite
def valid_configs(draw: st.DrawFn) -> dict[str, Any]:
    population = draw(st.integers(2, 200))
    return {
        "name": draw(st.from_regex(r"[a-z0-9][a-z0-9_.-]{0,10}", fullmatch=True)),
        "seed": draw(st.integers(0, 2**63 - 1)),
        "population_size": population,
        "num_elites": draw(st.integers(0, population - 1)),
        "tournament_size": draw(st.integers(1, population)),
        "mutation_rate": draw(st.floats(0, 1)),
        "num_timestamps": draw(st.integers(3, 1000)),
        "workers": draw(st.integers(1, 16)),
        "init": {"seconds_per_phase": draw(st.floats(0.01, 1.0))},
        "fitness": {"abs": draw(st.floats(0, 3)), "fall": draw(st.floats(0, 3))},
        "stages": [
            {"mass_kg": draw(st.floats(0.1, 10.0)), "generations": draw(st.integers(1, 1000))}
            for _ in range(draw(st.integers(1, 3)))
        ],
    }


def _toml_value(value: Any) -> str:
    if isinstance(value, bool | float):
        return toml_number(value)
    if isinstance(value, int):
        return str(value) if abs(value) < 10**4000 else "9" * 5000
    if isinstance(value, str):
        return BIG_TEXT.get(value, json.dumps(value))
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value[:1000]) + "]"
    if isinstance(value, dict):
        return (
            "{"
            + ", ".join(f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in value.items())
            + "}"
        )
    return '""'  # None has no TOML form


def _toml(document: Any) -> str:
    if not isinstance(document, dict):
        return f"value = {_toml_value(document)}\n"
    return "".join(f"{json.dumps(str(k))} = {_toml_value(v)}\n" for k, v in document.items())


def _check_loaded_config(cfg: RunConfig) -> None:
    data = cfg.model_dump(mode="json")
    json.dumps(data, allow_nan=False)  # config.json can always be written
    assert RunConfig.model_validate(data) == cfg


@FUZZ
@given(document=mutated(valid_configs()), kind=st.sampled_from(["toml", "json"]))
def test_fuzzed_configs_load_or_give_one_line(document: Any, kind: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"run.{kind}"
        path.write_text(_toml(document) if kind == "toml" else _text(document))
        start = time.process_time()
        try:
            cfg = load_config(path)
        except ConfigError as exc:
            event("refused")
            assert_one_line(str(exc), start=str(path))
        else:
            event("loaded")
            _check_loaded_config(cfg)
        assert time.process_time() - start < 2.0


@FUZZ
@given(document=valid_configs(), kind=st.sampled_from(["toml", "json"]))
def test_valid_configs_load(document: dict, kind: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"run.{kind}"
        path.write_text(_toml(document) if kind == "toml" else _text(document))
        _check_loaded_config(load_config(path))


# ------------------------------------------------------- the CLI, end to end
def run_cli(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str, float]:
    """Exit status, stdout, stderr and the CPU seconds the command took: "refused at once"
    is measured in this process's CPU time, which a busy machine does not stretch."""
    capsys.readouterr()
    start = time.process_time()
    code = main(list(args))
    elapsed = time.process_time() - start
    out, err = capsys.readouterr()
    return code, out, err, elapsed


def assert_refused(code: int, out: str, err: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert out == ""  # no partial result
    assert len(lines) == 1 and lines[0].startswith("evogait: error: "), err
    assert "Traceback" not in err


@pytest.fixture(scope="module", autouse=True)
def _warm_imports() -> None:
    """Import what the commands import, so the timings below measure only the refusal."""
    import evogait.evolve.runner  # noqa: F401
    import evogait.robot.build  # noqa: F401
    import evogait.sim.rollout  # noqa: F401


@fuzz_settings(25, fixtures=True)
@given(document=st.one_of(valid_gait_documents(), mutated(valid_gait_documents())))
def test_fuzzed_gait_files_through_simulate(capsys, document: Any) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gait.json"
        path.write_text(_text(document))
        try:
            gait = load_gait(str(path))
        except GaitFileError:
            gait = None
        if gait is not None and gait.period_s > 1.0:
            return  # valid and slow to simulate: the library check above covers it
        code, out, err, _ = run_cli(
            capsys, "simulate", "--gait", str(path), "--cycles", "1", "--json"
        )
        event("refused" if gait is None else "simulated")
        if gait is None:
            assert_refused(code, out, err)
        else:
            assert code == 0, err
            result = json.loads(out)
            assert result["period_s"] == gait.period_s and np.isfinite(result["distance_m"])


@fuzz_settings(25, fixtures=True)
@given(document=mutated(valid_configs()), kind=st.sampled_from(["toml", "json"]))
def test_fuzzed_configs_through_evolve_write_nothing(capsys, document: Any, kind: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"run.{kind}"
        path.write_text(_toml(document) if kind == "toml" else _text(document))
        try:
            load_config(path)
            return  # valid: evolving it is the runner tests' job
        except ConfigError:
            event("refused")
        out_dir = Path(tmp) / "out"
        code, out, err, _ = run_cli(capsys, "evolve", str(path), "--out", str(out_dir))
        assert_refused(code, out, err)
        assert not out_dir.exists()


# --------------------------------------------- the extreme inputs of issue 9
def _gait(**changes: Any) -> str:
    gait = GAITS["sinusoid"](a=[10.0], b=[1], c=[0.0], d=[512.0], motor_ids=(9,))
    document = json.loads(json.dumps(gait_to_dict(gait)))
    for key, value in changes.items():
        if key in document["params"]:
            document["params"][key] = value
        else:
            document[key] = value
    return _text(document)


GAIT_FILES = {
    "nan_frequency": _gait(b=[1e308]),
    "overflow_to_nan": json.dumps(
        {
            "format": "evogait-gait",
            "format_version": 1,
            "representation": "fourier",
            "units": "ax12",
            "period_s": 1.0,
            "motor_ids": [9],
            "hold": {},
            "params": {"d": [512.0], "a": [[1e308] * 10], "b": [[-1e308] * 10]},
        }
    ),  # fmt: skip
    "period_1e9": _gait(period_s=1e9),
    "period_1e308": _gait(period_s=1e308),
    "period_400_digits": _gait(period_s=10**400),
    "id_400_digits": _gait(motor_ids=[10**400]),
    "int_5000_digits": _gait(period_s=1.0).replace("1.0", "9" * 5000, 1),
    "million_motor_ids": _gait(motor_ids=[9] * 1_000_000),
    "nested_100000": "[" * 100_000 + "]" * 100_000,
    "huge_harmonics": _gait(b=[float(MAX_HARMONICS + 1)]),
    "period_string": _gait(period_s="1.0"),
}


@pytest.mark.parametrize("name", sorted(GAIT_FILES))
def test_extreme_gait_files(capsys, tmp_path: Path, name: str) -> None:
    path = tmp_path / f"{name}.json"
    path.write_text(GAIT_FILES[name])
    code, out, err, elapsed = run_cli(capsys, "simulate", "--gait", str(path), "--json")
    assert_refused(code, out, err)
    assert elapsed < 1.0


def test_non_utf8_gait_file(capsys, tmp_path: Path) -> None:
    path = tmp_path / "latin1.json"
    path.write_bytes(_gait(name="\xe9").replace("\\u00e9", "\xe9").encode("latin-1"))
    code, out, err, elapsed = run_cli(capsys, "simulate", "--gait", str(path))
    assert_refused(code, out, err)
    assert "UTF-8" in err and elapsed < 1.0


CONFIGS = {
    "inf_mass.toml": "[[stages]]\nmass_kg = inf\ngenerations = 1\n",
    "nan_weight.toml": "[fitness]\nabs = nan\n",
    "inf_sigma.json": '{"mutation_sigma": Infinity}',
    "overflow.json": '{"mutation_sigma": 1e999}',
    "mass_1e308.toml": "[[stages]]\nmass_kg = 1e308\ngenerations = 1\n",
    "mass_1e-300.toml": "[[stages]]\nmass_kg = 1e-300\ngenerations = 1\n",
    "population_2_63.toml": f"population_size = {2**63 - 1}\n",
    "million_workers.toml": "workers = 1000000\n",
    "timestamps_1e7.toml": "num_timestamps = 10000000\n",
    "seed_400_digits.toml": "seed = " + "9" * 400 + "\n",
    "int_5000_digits.json": '{"seed": ' + "9" * 5000 + "}",
    "nested_100000.json": "[" * 100_000 + "]" * 100_000,
    "nested_100000.toml": "a = " + "[" * 100_000 + "]" * 100_000 + "\n",
    "name_nul.json": json.dumps({"name": "run\x00x"}),
    "name_up.toml": 'name = "../.."\n',
    "name_slash.toml": 'name = "a/b"\n',
    "string_int.toml": 'population_size = "12"\n',
    "float_int.toml": "population_size = 12.5\n",
    "bool_int.json": '{"population_size": true}',
    "generations_1e9.toml": "[[stages]]\nmass_kg = 1.3\ngenerations = 1000000000\n",
    "sim_dt_tiny.toml": "sim_dt = 1e-300\n",
    "period_huge.toml": "[init]\nseconds_per_phase = 1e308\n",
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_extreme_configs(capsys, tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_text(CONFIGS[name])
    out_dir = tmp_path / "run"
    code, out, err, elapsed = run_cli(capsys, "evolve", str(path), "--out", str(out_dir))
    assert_refused(code, out, err)
    assert elapsed < 1.0
    assert not out_dir.exists()


def test_non_utf8_and_oversized_configs(capsys, tmp_path: Path) -> None:
    for name, data in (("latin1.toml", b'name = "\xe9"\n'), ("big.toml", b"#" * (2 << 20))):
        path = tmp_path / name
        path.write_bytes(data)
        code, out, err, elapsed = run_cli(capsys, "evolve", str(path), "--out", str(tmp_path / "r"))
        assert_refused(code, out, err)
        assert elapsed < 1.0 and not (tmp_path / "r").exists()


FLAGS = [
    ("model", "--mass", "1e308"),
    ("model", "--mass", "1e-300"),
    ("model", "--mass", "inf"),
    ("model", "--mass", "nan"),
    ("simulate", "--mass", "1e308"),
    ("simulate", "--cycles", "10000000"),
    ("simulate", "--cycles", "0"),
    ("simulate", "--moving-speed", "2000"),
    ("simulate", "--cycles", "12.5"),
    ("simulate", "--cycles", "1000"),  # 1000 x 11.8 s: past an hour of simulation
    ("evolve", "--population", str(2**63 - 1)),
    ("evolve", "--population", "1"),
    ("evolve", "--workers", "1000000"),
    ("evolve", "--seed", "9" * 400),
    ("evolve", "--seed", "-1"),
    ("evolve", "--generations", "1000000000"),
    ("evolve", "--population", "twelve"),
    ("evolve", "--out", "a\x00b"),
]


@pytest.mark.parametrize("args", FLAGS, ids=lambda a: " ".join(a)[:40])
def test_extreme_flags(capsys, tmp_path: Path, monkeypatch, args: tuple[str, ...]) -> None:
    monkeypatch.chdir(tmp_path)  # evolve's default run directory would land here
    code, out, err, elapsed = run_cli(capsys, *args)
    assert_refused(code, out, err)
    assert elapsed < 1.0
    assert not (tmp_path / "runs").exists()
    flag = args[1]
    assert flag in err or "Invalid value" in err
