"""``evogait adapt`` on tiny budgets (4 members, 1 trial, 2 s rollouts): what it writes
(adapted.json, a candidate set read_candidates reads, the run), the compensated gait's
per-servo shifts (the robot's own delays beyond the smallest, exactly), the search's
robot (the equalised one), a resume after a kill that ends bit-identically, the
steering set, and bad input as one line with exit status 2 that changes nothing."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from evogait.adapt.candidates import read_candidates
from evogait.adapt.deadtime import equalised, shift_columns
from evogait.adapt.search import search_model
from evogait.cli import main
from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.evolve.rundir import TIMING_KEYS
from evogait.gait import load_gait, load_gait_file, save_gait
from evogait.robot.file import load_robot_file
from evogait.robot.params import SERVO_MODELS, RobotParams

LATENCIES = {9: 0.02, 10: 0.026, 11: 0.031, 12: 0.02, 13: 0.04, 15: 0.022, 18: 0.035}
PAIRS = ", ".join(f"[{i}, {s}]" for i, s in LATENCIES.items())
BOT = f"""robot = "bioloid-a"
name = "test-bot"

[servo]
latency_s = 0.024
joint_latencies_s = [{PAIRS}]
joint_stiffness_scales = [[13, 0.9], [14, 1.1]]

[uncertainty]
joint_latencies_s = [[9, 0.001], [10, 0.002], [11, 0.001], [13, 0.002]]
joint_stiffness_scales = [[13, 0.05], [14, 0.05]]

[made_by]
command = "written by hand for the test"
"""
TINY = ["--population", "4", "--trials", "1", "--duration", "2", "--candidate-trials", "2"]


@pytest.fixture(scope="module")
def bot(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("robot") / "bot.toml"
    path.write_text(BOT)
    return path


def adapt(*args: str) -> int:
    return main(["adapt", *args])


@pytest.fixture(scope="module")
def compensated(bot, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "comp"
    assert adapt("fast", "--robot", str(bot), "--generations", "2", *TINY, "--out", str(out)) == 0
    return out


def _found(run: Path) -> list:
    """The candidates a finished run offers, as the search found them (not shifted)."""
    from evogait.adapt.results import gather
    from evogait.evolve.problem import start_gait
    from evogait.evolve.rundir import read_config

    cfg = read_config(run)[0]
    return gather(run, cfg, start_gait(cfg))


def _chosen_as_found(out: Path) -> dict:
    from evogait.gait import gait_to_dict

    chosen = json.loads((out / "adapted.json").read_text())["meta"]["made_by"]["score"]["chosen"]
    return gait_to_dict(dict((n, g) for n, g, _ in _found(out / "run"))[chosen])


def rows(run: Path) -> list[dict]:
    lines = (run / "metrics.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(x).items() if k not in TIMING_KEYS} for x in lines]


def test_adapt_writes_the_adapted_gait_its_candidates_and_the_run(compensated, bot):
    out = compensated
    assert {p.name for p in out.iterdir()} == {
        "adapt.json", "adapted.json", "candidates", "run",
    }  # fmt: skip
    gait = load_gait_file(out / "adapted.json")
    made = json.loads((out / "adapted.json").read_text())["meta"]["made_by"]
    assert made["command"].startswith("evogait adapt fast --robot ")
    assert made["robot_file"]["name"] == "test-bot"
    assert made["robot_file"]["made_by"] == {"command": "written by hand for the test"}
    assert made["seed"] == 0 and made["generations"] == 2 and made["start_gait"] == "fast"
    assert made["compensate"] is True
    score = made["score"]
    assert score["trials"] == 2 and {"start", "start_played", "adapted"} <= set(score)
    assert all(np.isfinite(score[k]["speed_m_s"]) for k in ("start", "adapted"))
    got = read_candidates(out / "candidates")
    assert 3 <= len(got.candidates) <= 10 and got.robot == "bioloid-a"
    names = [c.name for c in got.candidates]
    assert names[:3] == ["result", "start", "mean"] and len(set(names)) == len(names)
    tables = {c.gait.to_matrix(256).table.tobytes() for c in got.candidates}
    assert len(tables) == len(got.candidates)  # distinct gaits
    # The adapted gait is the candidate of the highest search fitness on new trials of
    # the search's ranges; each speed is its descriptor's first value.
    fresh = score["search_trials"]
    assert list(fresh) == names and all(v is None or np.isfinite(v) for v in fresh.values())
    chosen = names.index(score["chosen"])
    assert fresh[score["chosen"]] == max(v for v in fresh.values() if v is not None)
    np.testing.assert_array_equal(got.candidates[chosen].gait.table, gait.table)
    for c in got.candidates:
        assert c.sim_speed_m_s == c.descriptor[0] and c.sim_speed_sd_m_s >= 0
    assert got.candidates[chosen].sim_speed_m_s == score["adapted"]["speed_m_s"]


def test_the_compensated_gait_shifts_each_servo_by_its_own_extra_delay(compensated, bot):
    made = json.loads((compensated / "adapted.json").read_text())["meta"]["made_by"]
    smallest = min(min(LATENCIES.values()), 0.024)  # servos without their own: 24 ms
    want = {str(i): LATENCIES.get(i, 0.024) - smallest for i in range(9, 19)}
    assert made["shifts_s"] == want
    assert made["shifts_s"]["13"] == 0.04 - 0.02 and made["shifts_s"]["14"] == 0.024 - 0.02
    # The table is the chosen candidate's as the search found it, each column sampled
    # that much earlier.
    found = dict((n, g) for n, g, _ in _found(compensated / "run"))[made["score"]["chosen"]]
    shifts = {int(k): v for k, v in want.items()}
    adapted = load_gait_file(compensated / "adapted.json")
    np.testing.assert_array_equal(adapted.table, shift_columns(found, shifts).table)


def test_the_search_meets_the_equalised_robot(compensated, bot):
    rf = load_robot_file(bot)
    cfg = json.loads((compensated / "run" / "config.json").read_text())
    assert cfg["simulation"]["model"]["servo"]["latency_s"] == 0.02
    assert "joint_latencies_s" not in cfg["simulation"]["model"]["servo"]
    base = RobotParams(mass_kg=1.7, servo=SERVO_MODELS["measured"])
    assert search_model(rf, True, 1.7).overrides.apply(base) == equalised(rf.params(1.7))
    assert search_model(rf, False, 1.7) == rf.model
    ranges = cfg["randomise"]
    assert ranges["servo_latency_s"][0] < 0 < ranges["servo_latency_s"][1]
    assert ranges["latency_s"] == [0.02, 0.02] and ranges["mass_scale"] == [1.0, 1.0]
    assert cfg["search"]["keep_start"] is True and cfg["search"]["strategy"] == "cmaes"
    assert cfg["fitness"]["walk"] > 0 and cfg["fitness"]["distance"] == "speed"


def test_without_compensation_the_gait_is_written_as_found(bot, tmp_path):
    gait_file = tmp_path / "my_walk.json"  # a gait file: OUT keeps a copy the run reads
    save_gait(load_gait("fast"), gait_file, name="my walk")
    out = tmp_path / "plain"
    argv = [str(gait_file), "--robot", str(bot), "--generations", "1", *TINY, "--no-compensate"]
    assert adapt(*argv, "--out", str(out)) == 0
    assert (out / "start.json").read_bytes() == gait_file.read_bytes()
    init = json.loads((out / "run" / "config.json").read_text())["search"]["init"]
    assert init["gait"] == str((out / "start.json").absolute())
    adapted = json.loads((out / "adapted.json").read_text())
    found = _chosen_as_found(out)
    assert adapted["params"] == found["params"] and adapted["period_s"] == found["period_s"]
    assert set(adapted["meta"]["made_by"]["shifts_s"].values()) == {0.0}
    model = json.loads((out / "run" / "config.json").read_text())["simulation"]["model"]
    assert model["servo"]["joint_latencies_s"][0] == [9, 0.02]


def test_a_robot_file_without_per_servo_tables_warns_and_adapts(tmp_path, capsys):
    (tmp_path / "whole.toml").write_text('robot = "bioloid-a"\n[servo]\nlatency_s = 0.03\n')
    out = tmp_path / "whole"
    argv = ["fast", "--robot", str(tmp_path / "whole.toml"), "--generations", "1", *TINY]
    assert adapt(*argv, "--out", str(out)) == 0
    err = capsys.readouterr().err
    warnings = [x for x in err.splitlines() if x.startswith("evogait: warning:")]
    assert len(warnings) == 1 and "no per-servo tables" in warnings[0]
    adapted = json.loads((out / "adapted.json").read_text())
    assert adapted["params"] == _chosen_as_found(out)["params"]  # nothing to shift


def test_a_rerun_after_a_kill_ends_bit_identically(bot, tmp_path):
    argv = ["fast", "--robot", str(bot), "--generations", "12", *TINY, "--seed", "3"]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    cmd = [sys.executable, "-m", "evogait.cli", "adapt", *argv, "--out", str(cut)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    first = cut / "run" / "checkpoints" / "s00_g000001.npz"
    deadline = time.monotonic() + 120
    try:
        while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        proc.kill()
        proc.wait()
    assert first.exists() and not (cut / "adapted.json").exists()
    assert load_checkpoint(find_latest(cut / "run"))["generation"] < 11
    assert adapt(*argv, "--out", str(cut)) == 0  # the same command: it resumes
    assert adapt(*argv, "--out", str(whole)) == 0
    a, b = load_checkpoint(find_latest(cut / "run")), load_checkpoint(find_latest(whole / "run"))
    assert a["generation"] == b["generation"] == 11
    assert a["population"].tobytes() == b["population"].tobytes()
    assert a["fitness"].tobytes() == b["fitness"].tobytes()
    assert rows(cut / "run") == rows(whole / "run")
    for name in ("adapted.json", "candidates/candidates.json", "candidates/c00.json"):
        assert (cut / name).read_bytes() == (whole / name).read_bytes(), name
    # A finished one reruns as done: nothing changes.
    before = (cut / "adapted.json").stat().st_mtime_ns
    assert adapt(*argv, "--out", str(cut)) == 0
    assert (cut / "adapted.json").stat().st_mtime_ns == before


def test_a_steering_set_is_adapted_role_by_role(bot, tmp_path):
    from evogait.steer import load_set

    out = tmp_path / "set"
    argv = ["--set", "builtin", "--robot", str(bot), "--generations", "1", *TINY]
    assert adapt(*argv, "--out", str(out), "--candidate-trials", "1") == 0
    adapted = load_set(out / "set" / "set.toml")
    for role in ("forward", "backward", "side-left", "side-right"):
        assert (out / role / "run" / "best.json").is_file()
        assert len(read_candidates(out / role / "candidates").candidates) >= 2
        mine = load_gait_file(out / role / "adapted.json")
        np.testing.assert_array_equal(adapted[role].table, mine.table)
    for role in ("turn-left", "turn-right"):  # compensated, not searched
        assert not (out / role / "run").exists()
        mine = load_gait_file(out / role / "adapted.json")
        made = json.loads((out / role / "adapted.json").read_text())["meta"]["made_by"]
        start = load_gait(role)
        shifts = {int(k): v for k, v in made["shifts_s"].items()}
        np.testing.assert_array_equal(mine.table, shift_columns(start, shifts).table)
    cfg = json.loads((out / "side-left" / "run" / "config.json").read_text())
    assert cfg["fitness"]["direction"] == "left" and not cfg["search"]["oscillator"]["symmetric"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["nope", "--robot", "{bot}"], "'nope': no such gait file"),
        (["fast", "--robot", "{long}"], "is a robot file of bioloid-a-long, and fast a gait"),
        (["fast", "--robot", "{bot}", "--minutes", "0"], "--minutes must be above 0"),
        (["fast", "--robot", "{bot}", "--minutes", "-3"], "--minutes must be above 0"),
        (["fast", "--robot", "{bot}", "--minutes", "601"], "at most 600"),
        (["fast", "--robot", "{bot}", "--minutes", "nan"], "--minutes"),
        (["fast", "--robot", "bioloid-a"], "--robot takes a robot file"),
        (["fast", "--robot", "{bot}", "--set", "builtin"], "not both"),
        (["turn-left", "--robot", "{bot}"], "turn-left turns, and no fitness scores a turn"),
        (["--robot", "{bot}"], "give a GAIT to adapt"),
        (["fast", "--robot", "{bot}", "--out", "{busy}"], "holds other files"),
        (
            ["fast", "--robot", "{bot}", "--out", "{done}", "--seed", "1"],
            "an adaptation with other settings (",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2_and_changes_nothing(
    args, message, bot, compensated, tmp_path, capsys
):
    (tmp_path / "long.toml").write_text('robot = "bioloid-a-long"\n[servo]\nlatency_s = 0.03\n')
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "mine.txt").write_text("keep me")
    names = {"bot": bot, "long": tmp_path / "long.toml", "busy": busy, "done": compensated}
    before = sorted(p.name for p in compensated.iterdir())
    argv = [a.format(**{k: str(v) for k, v in names.items()}) for a in args]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "new")]
    assert adapt(*argv, "--generations", "1", *TINY) == 2
    err = capsys.readouterr().err
    assert err.startswith("evogait: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert (busy / "mine.txt").read_text() == "keep me"
    assert not (tmp_path / "new").exists()
    assert sorted(p.name for p in compensated.iterdir()) == before


def test_the_adapted_gait_is_the_highest_on_new_trials_the_first_of_equals():
    from evogait.adapt.finish import choose_adapted
    from evogait.adapt.results import TrialScore

    def of(fitness):  # noqa: ANN001, ANN202
        return TrialScore(fitness, 0.1, 0.0, (0.1, 0.0, 0.0), 0.0)

    assert choose_adapted([of(0.05), of(0.11), of(0.09)]) == 1
    assert choose_adapted([of(None), of(0.02), of(0.02)]) == 1  # not finite: never
    assert choose_adapted([of(-0.3), of(None)]) == 0
