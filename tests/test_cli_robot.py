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


# --- issue 20: every command reads a robot file the same way ----------------------------
BAD_ROBOT_FILES = {
    "on_stand": ('robot = "bioloid-a"\n[body]\non_stand = true\n', "stand"),
    "servo_99": ('robot = "bioloid-a"\n[servo]\njoint_slopes = [[99, 32]]\n', "servo ID 99"),
    "servo_twice": (
        'robot = "bioloid-a"\n[servo]\njoint_slopes = [[5, 32], [5, 64]]\n',
        "names servo ID 5 twice",
    ),
    "made_by_3000_deep": (
        'robot = "bioloid-a"\n[made_by' + ".a" * 3000 + "]\nv = 1\n",
        "nested deeper than 16",
    ),
    "made_by_dotted_3000": (
        'robot = "bioloid-a"\nmade_by.' + "a." * 3000 + "v = 1\n",
        "nested deeper than 16",
    ),
    "made_by_inf": ('robot = "bioloid-a"\n[made_by]\nfit = { rms = inf }\n', "fit.rms: must be"),
    "made_by_long": (
        'robot = "bioloid-a"\n[made_by]\nnote = "' + "x" * 70_000 + '"\n',
        "a string of 70000",
    ),
}
COMMANDS = {
    "model": ("model",),
    "simulate": ("simulate", "--cycles", "1"),
    "robustness": ("robustness", "original", "--trials", "1", "--cycles", "1"),
    "evolve": ("evolve",),
}


def _main(capsys, *args: str) -> tuple[int, str, str]:
    from evogait.cli import main

    capsys.readouterr()
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", sorted(BAD_ROBOT_FILES))
def test_every_command_refuses_a_bad_robot_file_alike(tmp_path, capsys, monkeypatch, name):
    text, expect = BAD_ROBOT_FILES[name]
    path = tmp_path / "robot.toml"
    path.write_text(text)
    monkeypatch.chdir(tmp_path)  # evolve's default run directory would go here
    errors = set()
    for command in COMMANDS.values():
        code, out, err = _main(capsys, *command, "--robot", str(path))
        lines = err.strip().splitlines()
        assert code == 2 and out == "" and len(lines) == 1, (command, err)
        assert lines[0].startswith("evogait: error: ") and expect in lines[0], err
        errors.add(lines[0])
    assert len(errors) == 1  # the same line from every command
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.toml"]  # no run directory


def test_evolve_copies_the_largest_accepted_robot_file(tmp_path, capsys):
    from evogait.robot.file import load_robot_file
    from robot.test_robot_file import largest_robot_file

    text = largest_robot_file().replace("[servo]\n", "[servo]\nlatency_s = 0.03\n")
    robot = tmp_path / "big.toml"
    robot.write_text(text)
    assert robot.stat().st_size > 990_000
    config = tmp_path / "small.toml"
    config.write_text(
        "[search]\npopulation_size = 4\nnum_elites = 1\ntournament_size = 2\n"
        "[simulation]\nduration_s = 0.1\n[[stages]]\nmass_kg = 0.58\ngenerations = 1\n"
    )
    out_dir = tmp_path / "run"
    code, out, err = _main(
        capsys, "evolve", str(config), "--robot", str(robot), "--out", str(out_dir)
    )
    assert code == 0, err
    copy = out_dir / "robot.toml"
    assert copy.read_text() == text and load_robot_file(copy) == load_robot_file(robot)
    cfg = json.loads((out_dir / "config.json").read_text())
    assert cfg["simulation"]["model"] == {"servo": {"latency_s": 0.03}, "body": {}}
    assert "made_by" not in json.dumps(cfg)
