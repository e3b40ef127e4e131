"""A run on the second robot: the robot is carried by the run's config, end to end.

``simulation.robot`` reaches evaluation (``EvalSpec``/``Scenario``), the evolved gaits
(``tick_genome.gait_of``: they name their robot), checkpoints and resume, and the report's
re-simulation (``viz.rundata``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.evolve.config import parse_config
from evogait.evolve.rundir import load_run_config
from evogait.evolve.runner import create_run, run_evolution
from evogait.gait import load_gait
from evogait.viz.rundata import load_run, simulate_entries

LONG = {
    "name": "long",
    "search": {
        "population_size": 6,
        "num_elites": 1,
        "tournament_size": 2,
        "init": {"seconds_per_phase": 0.2},
    },
    "simulation": {"robot": "bioloid-a-long", "num_cycles": 1},
    "evaluation": {"workers": 2},
    "stages": [{"mass_kg": 0.58, "generations": 2}, {"mass_kg": 1.3, "generations": 2}],
}


def stop_at(stage: int, generation: int):
    def progress(row: dict) -> None:
        if (row["stage"], row["generation"]) == (stage, generation):
            raise KeyboardInterrupt

    return progress


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The uninterrupted run and one killed in stage 1 and resumed."""
    root = tmp_path_factory.mktemp("long")
    ref = create_run(parse_config(LONG), root / "ref")
    run_evolution(ref)
    run = create_run(parse_config(LONG), root / "run")
    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop_at(1, 0))
    assert find_latest(run).name == "s00_g000000.npz"
    run_evolution(run)
    return ref, run


def test_the_run_evolves_on_its_robot_and_resumes_to_the_same_result(runs):
    ref, run = runs
    assert json.loads((run / "config.json").read_text())["simulation"]["robot"] == (
        "bioloid-a-long"
    )
    assert load_run_config(run).simulation.robot == "bioloid-a-long"
    a, b = load_checkpoint(find_latest(ref)), load_checkpoint(find_latest(run))
    np.testing.assert_array_equal(a["population"], b["population"])
    np.testing.assert_array_equal(a["fitness"], b["fitness"])
    for name in ("best_stage1.json", "best.json"):
        assert (run / name).read_bytes() == (ref / name).read_bytes()
    best = json.loads((run / "best.json").read_text())
    assert best["meta"]["robot"] == "bioloid-a-long"
    assert load_gait(run / "best.json").robot == "bioloid-a-long"


def test_report_data_resimulates_to_the_logged_fitness_on_the_run_robot(runs):
    _, run = runs
    data = load_run(run)
    assert [e.source for e in data.bests] == ["best_stage1.json", "best_stage2.json"]
    results = simulate_entries(data.bests, data.config, num_threads=1)
    for r in results:
        assert r.robot.name == "bioloid-a-long"
        assert r.metrics["fitness"] == r.entry.logged["fitness"]
        assert r.metrics == {**r.metrics, **r.entry.logged}
    # The same gaits on the Type A score otherwise: the robot was really the long one.
    on_a = parse_config({**LONG, "simulation": {"num_cycles": 1}})
    other = simulate_entries(data.bests, on_a, num_threads=1)
    assert [r.metrics["fitness"] for r in other] != [r.metrics["fitness"] for r in results]
