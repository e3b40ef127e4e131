"""``--robot`` on ``evogait model`` and ``simulate``: the choices come from ROBOTS."""

from __future__ import annotations

import json

import pytest

from evogait.robot import ROBOTS
from evogait.robot.bioloid_a_long import PHYSICAL_MASS_KG
from test_cli import run  # the subprocess runner of the CLI tests (tests/ is on sys.path)


def test_model_of_each_robot():
    heights = {}
    for name in ROBOTS:
        out = run("model", "--robot", name, "--json")
        assert out.returncode == 0, out.stderr
        data = json.loads(out.stdout)
        assert data["robot"] == name and [j["id"] for j in data["joints"]] == list(range(1, 19))
        heights[name] = data["standing_height_m"]
    assert heights["bioloid-a-long"] > heights["bioloid-a"] + 0.02
    out = run("model", "--robot", "bioloid-a-long", "--preset", "physical")
    assert f"total mass          {PHYSICAL_MASS_KG:.3f} kg" in out.stdout
    assert "--robot bioloid-a-long" in out.stdout.splitlines()[0]


def test_simulate_on_the_second_robot():
    out = run("simulate", "--robot", "bioloid-a-long", "--cycles", "1", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["mass_kg"] == pytest.approx(0.58) and not result["unstable"]
    assert result["distance_m"] > 0.05


def test_unknown_robot_is_refused_with_the_choices():
    out = run("simulate", "--robot", "bioloid-b", "--cycles", "1")
    assert out.returncode == 2 and "bioloid-a-long" in out.stderr
    assert "Traceback" not in out.stderr


IDENTIFIED = 'robot = "bioloid-a"\n[servo]\nlatency_s = 0.05\nstiffness_scale = 0.6\n'


def test_simulate_with_a_robot_file_plays_the_identified_robot(tmp_path):
    from evogait.gait import original_gait
    from evogait.robot.file import load_robot_file
    from evogait.score import simulate_and_score
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    path = tmp_path / "robot.toml"
    path.write_text(IDENTIFIED)
    plain = run("simulate", "--cycles", "1", "--json")
    ident = run("simulate", "--robot", str(path), "--cycles", "1", "--json")
    assert plain.returncode == ident.returncode == 0, ident.stderr
    a, b = json.loads(plain.stdout), json.loads(ident.stdout)
    assert a["energy_j"] != b["energy_j"]
    with Simulator(1) as sim:
        params = load_robot_file(path).params(0.58)
        (lib,) = simulate_and_score(sim, [original_gait()], Scenario(robot=params, num_cycles=1))
    assert b == {**b, **{k: v for k, v in lib.metrics.items() if k in b}}
    out = run("model", "--robot", str(path), "--json")
    assert out.returncode == 0 and json.loads(out.stdout)["robot"] == "bioloid-a"


@pytest.mark.parametrize(
    "text, expect",
    [
        (None, "no such file"),
        ('robot = "bioloid-a"\ncolour = 1\n', "colour: unknown key"),
        ('robot = "bioloid-a"\n[servo]\nlatency_s = "x"\n', "latency_s"),
        ('robot = "bioloid-a"\n[servo]\nlatency_s = nan\n', "finite"),
        ('robot = "bioloid-b"\n', "unknown robot"),
    ],
)
def test_a_bad_robot_file_is_one_line_exit_2(tmp_path, text, expect):
    path = tmp_path / "robot.toml"
    if text is not None:
        path.write_text(text)
    for command in (("simulate", "--cycles", "1"), ("robustness", "original"), ("evolve",)):
        out = run(*command, "--robot", str(path))
        assert out.returncode == 2 and expect in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr
