"""Fixtures for the viz tests: headless GL and one tiny real run shared by all tests."""

from __future__ import annotations

import os

# Headless offscreen rendering. This only takes effect if mujoco is not imported yet;
# otherwise evogait.viz.video renders in a child process with EGL or OSMesa.
if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

# Two stages (0.58 -> 1.3 kg), 6 individuals, 1 cycle of a gait played 4.3x faster
# than the thesis' (2.7 s per cycle): a few seconds on 2 cores.
TINY_RUN = {
    "name": "tiny",
    "population_size": 6,
    "num_elites": 1,
    "tournament_size": 2,
    "num_cycles": 1,
    "workers": 2,
    "init": {"seconds_per_phase": 0.2},
    "fitness": {"abs": 1.0},
    "stages": [{"mass_kg": 0.58, "generations": 2}, {"mass_kg": 1.3, "generations": 2}],
}


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """A finished two-stage run directory made by the real runner."""
    from evogait.evolve.config import parse_config
    from evogait.evolve.runner import create_run, run_evolution

    run_dir = tmp_path_factory.mktemp("runs") / "tiny"
    create_run(parse_config(TINY_RUN), run_dir)
    run_evolution(run_dir)
    return run_dir


@pytest.fixture(scope="session")
def tiny_report(tiny_run, tmp_path_factory):
    """build_report of the tiny run, with its video."""
    from evogait.viz.report import build_report

    calls = []
    out = tmp_path_factory.mktemp("report")
    res = build_report(tiny_run, out, progress_fn=lambda *a: calls.append(a))
    res["progress_calls"] = calls
    return res
