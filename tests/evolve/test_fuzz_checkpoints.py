"""Forged CMA-ES and NSGA-II checkpoints (arrays edited, digest recomputed): `evogait
resume`, `report` and `front` refuse each with one line and exit 2, never a traceback and
never a resumed run that differs; an untouched one resumes to the uninterrupted result.

The listed edits of issue 20 and their neighbours first, then a Hypothesis fuzz of the
arrays in the style of tests/test_fuzz_inputs.py. The tiny runs are made once per module
and copied.
"""

from __future__ import annotations

import numpy as np
import pytest
from forge import (
    CUT,
    assert_refused,
    cli,
    cut_copy,
    finished_run,
    read_members,
    rewrite,
    snapshot,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tiny_run import assert_same_run

STRATEGIES = ("cmaes", "nsga2")


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> dict[str, object]:
    root = tmp_path_factory.mktemp("finished")
    return {s: finished_run(s, root / s) for s in STRATEGIES}


@pytest.fixture(scope="module")
def fresh(tmp_path_factory, finished):
    """fresh(strategy) -> a new cut copy of that finished run (its generation-1 checkpoint)."""
    root = tmp_path_factory.mktemp("cut")
    count = iter(range(10**6))

    def make(strategy: str):
        return cut_copy(finished[strategy], root / f"{strategy}{next(count)}")

    return make


def _set(key: str, fn):
    def edit(header, arrays):
        arrays[key] = fn(arrays[key].copy())
        return header, arrays

    return edit


def _put(a: np.ndarray, index, value) -> np.ndarray:
    a[index] = value
    return a


def _drop_strategy(header, arrays):
    return header, {k: v for k, v in arrays.items() if not k.startswith("strategy.")}


def _other_strategys(finished, strategy: str):
    other = "nsga2" if strategy == "cmaes" else "cmaes"

    def edit(header, arrays):
        _, theirs = read_members(finished[other] / "checkpoints" / CUT)
        mine = {k: v for k, v in arrays.items() if not k.startswith("strategy.")}
        return header, {**mine, **{k: v for k, v in theirs.items() if k.startswith("strategy.")}}

    return edit


def _header(key: str, fn):
    def edit(header, arrays):
        header[key] = fn(header[key])
        return header, arrays

    return edit


def _one_member_less(header, arrays):
    """The last member gone from the population, fitness and metrics alike."""
    arrays["population"], arrays["fitness"] = arrays["population"][:-1], arrays["fitness"][:-1]
    header["metrics"] = header["metrics"][:-1]
    return header, arrays


def _best_metrics(header, arrays):
    i = int(np.argmax(np.where(np.isfinite(arrays["fitness"]), arrays["fitness"], -np.inf)))
    header["metrics"][i] = {**header["metrics"][i], "dx_m": 9.0, "distance_m": 9.0}
    return header, arrays


def _with(**arrays):
    def edit(header, old):
        return header, {**old, **arrays}

    return edit


# Each edit with the words its refusal names (the first thing the check finds wrong).
COMMON = {
    "strategy arrays dropped": (_drop_strategy, "strategy arrays none"),
    "an extra array": (_with(**{"strategy.extra": np.zeros(3)}), "strategy arrays"),
    "population of another size": (_one_member_less, "population shape"),
    "population float32": (_set("population", lambda a: a.astype(np.float32)), "population"),
    "population gene out of range": (
        _set("population", lambda a: _put(a, (0, 0, 0), 5000.0)),
        "outside",
    ),
    "fitness NaN (not told)": (_set("fitness", lambda a: _put(a, 0, np.nan)), "fitness"),
    "fitness +inf": (_set("fitness", lambda a: _put(a, 1, np.inf)), "fitness"),
    "fitness raised": (_set("fitness", lambda a: a + 0.5), "does not belong"),
    "generation number changed": (_header("generation", lambda g: g + 1), "does not belong"),
    "generation number lowered": (_header("generation", lambda g: g - 1), "does not belong"),
    "a history row removed": (_header("history", lambda h: h[:-1]), "history"),
    "the best member's metrics edited": (_best_metrics, "does not belong"),
    "member metrics dropped": (_header("metrics", lambda m: [{}, *m[1:]]), "does not belong"),
}
CMAES = {
    "history row removed": (_set("strategy.history", lambda a: a[:-1]), "history shape"),
    "history row added": (
        _set("strategy.history", lambda a: np.concatenate([a[:1], a])),
        "history shape",
    ),
    "history value changed": (
        _set("strategy.history", lambda a: _put(a, (0, 2), a[0, 2] + 1.0)),
        "history of generation 0",
    ),
    "NaN mean": (_set("strategy.mean", lambda a: _put(a, (0, 0), np.nan)), "mean holds NaN"),
    "inf mean": (_set("strategy.mean", lambda a: _put(a, (1, 1), np.inf)), "mean holds NaN"),
    "mean moved": (_set("strategy.mean", lambda a: a + 1.0), "replay"),
    "mean of another shape": (_set("strategy.mean", lambda a: a[:-1]), "mean shape"),
    "mean int64": (_set("strategy.mean", lambda a: a.astype(np.int64)), "mean is not float64"),
    "seed changed": (_set("strategy.seed", lambda a: a + 1), "replay"),
    "seed zero": (_set("strategy.seed", lambda a: a * 0), "seed"),
    "seed float": (_set("strategy.seed", lambda a: a.astype(np.float64)), "seed is not int64"),
}
NSGA2 = {
    "objectives of the wrong shape": (
        _set("strategy.objectives", lambda a: a[:, :2]),
        "objectives shape",
    ),
    "objectives of another size": (
        _set("strategy.objectives", lambda a: a[:-1]),
        "NSGA-II state arrays do not match",
    ),
    "objective edited": (
        _set("strategy.objectives", lambda a: _put(a, (0, 0), 7.0)),
        "objectives are not those",
    ),
    "objective inf": (
        _set("strategy.objectives", lambda a: _put(a, (0, 1), np.inf)),
        "objectives hold inf",
    ),
    "rank edited": (_set("strategy.rank", lambda a: a + 1), "ranks or crowding"),
    "rank -1 (not told)": (_set("strategy.rank", lambda a: _put(a, 0, -1)), "negative"),
    "rank float": (_set("strategy.rank", lambda a: a.astype(np.float64)), "rank is not int64"),
    "crowding edited": (_set("strategy.crowding", lambda a: np.full_like(a, 0.25)), "crowding"),
    "crowding NaN": (_set("strategy.crowding", lambda a: _put(a, 0, np.nan)), "crowding"),
}
CASES = [
    pytest.param(s, name, id=f"{s}: {name}")
    for s, own in (("cmaes", CMAES), ("nsga2", NSGA2))
    for name in [*COMMON, *own, "another strategy's arrays"]
]


def _edit(finished, strategy: str, name: str):
    if name == "another strategy's arrays":
        return _other_strategys(finished, strategy), "strategy arrays"
    return {**COMMON, **(CMAES if strategy == "cmaes" else NSGA2)}[name]


@pytest.mark.parametrize("strategy, name", CASES)
def test_a_forged_checkpoint_is_refused_by_resume_report_and_front(
    finished, fresh, tmp_path, strategy, name
):
    run = fresh(strategy)
    edit, words = _edit(finished, strategy, name)
    rewrite(run / "checkpoints" / CUT, edit)
    before = snapshot(run)
    line = assert_refused(*cli("resume", str(run))[::2], words)
    assert "does not belong to this run" in line or "not an evogait checkpoint" in line, line
    assert snapshot(run) == before  # nothing written, nothing lost
    assert_refused(*cli("report", str(run), "--no-video", "--out", str(tmp_path / "r"))[::2],
                   words)  # fmt: skip
    assert not (tmp_path / "r").exists()
    if strategy == "nsga2":
        assert_refused(*cli("front", str(run))[::2], words)
    assert snapshot(run) == before


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_an_untouched_checkpoint_rewritten_resumes_to_the_uninterrupted_run(
    finished, fresh, strategy
):
    run = fresh(strategy)
    rewrite(run / "checkpoints" / CUT, lambda h, a: (h, a))  # the same bytes' digest
    code, out, err = cli("resume", str(run))
    assert code == 0 and out.startswith("done: best fitness"), err
    assert_same_run(finished[strategy], run)


# -- fuzz --------------------------------------------------------------------------------

FUZZ = settings(
    derandomize=True,
    max_examples=30,
    deadline=None,  # a refusal takes well under a second; an accepted resume a few
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    database=None,
)
KINDS = ("drop", "add", "shape", "dtype", "nan", "inf", "-inf", "value", "none")


def _changed(a: np.ndarray, kind: str, where: int, draw_dtype) -> np.ndarray:
    """``a`` changed as ``kind`` says at flat index ``where`` (mod its size)."""
    if kind == "shape":
        return a[:-1] if a.ndim and len(a) > 1 else np.concatenate([a.ravel(), a.ravel()])
    if kind == "dtype":
        return a.astype(draw_dtype if a.dtype != draw_dtype else np.float32)
    b = a.astype(np.float64) if kind in ("nan", "inf", "-inf") else a.copy()
    if b.size == 0:
        return np.zeros(1)
    flat = b.reshape(-1)
    i = where % flat.size
    if kind == "value":
        x = flat[i]
        flat[i] = x + 1 + abs(x) if np.isfinite(x) else 0.5  # always another value
    else:
        flat[i] = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf}[kind]
    return b


@FUZZ
@given(
    strategy=st.sampled_from(STRATEGIES),
    kind=st.sampled_from(KINDS),
    member=st.integers(0, 10**6),
    where=st.integers(0, 10**6),
    dtype=st.sampled_from([np.float32, np.float64, np.int64, np.int32, np.uint8]),
)
def test_fuzzed_checkpoint_arrays_are_refused_in_one_line_or_resume_identically(
    finished, fresh, strategy, kind, member, where, dtype
):
    run = fresh(strategy)
    path = run / "checkpoints" / CUT
    _, original = read_members(path)
    names = sorted(original)
    name = names[member % len(names)]

    def edit(header, arrays):
        if kind == "drop":
            del arrays[name]
        elif kind == "add":
            arrays[f"strategy.x{member % 7}"] = np.arange(where % 5 + 1, dtype=dtype)
        elif kind != "none":
            arrays[name] = _changed(arrays[name], kind, where, dtype)
        return header, arrays

    rewrite(path, edit)
    _, forged = read_members(path)
    same = forged.keys() == original.keys() and all(
        forged[k].dtype == original[k].dtype
        and forged[k].shape == original[k].shape
        and forged[k].tobytes() == original[k].tobytes()
        for k in original
    )
    before = snapshot(run)
    code, out, err = cli("resume", str(run))
    if same:  # nothing changed (e.g. NaN where a NaN was): the uninterrupted result
        assert code == 0 and out.startswith("done:"), err
        assert_same_run(finished[strategy], run)
        return
    assert_refused(code, err)
    assert snapshot(run) == before
    if strategy == "nsga2":
        assert_refused(*cli("front", str(run))[::2])
