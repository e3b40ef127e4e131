"""``evogait identify``: the table, the robot file, one-line refusals."""

from __future__ import annotations

import json
import tomllib

import pytest

from evogait.cli import main
from evogait.hardware.recording import recording_to_dict, save_recording
from evogait.robot.file import load_robot_file


@pytest.fixture
def files(tmp_path, recordings):
    paths = [tmp_path / "step.json", tmp_path / "gait.json"]
    for rec, path in zip(recordings, paths, strict=True):
        save_recording(rec, path)
    return [str(p) for p in paths]


def test_identify_prints_the_table_and_writes_a_robot_file(files, tmp_path, capsys):
    out = tmp_path / "robot.toml"
    argv = ["identify", *files, "--params", "kp,latency,torso_com", "--out", str(out)]
    assert main([*argv, "--restarts", "2", "--max-evals", "6"]) == 0
    captured = capsys.readouterr()
    assert "stiffness_scale" in captured.out and "torso_com_y_m" in captured.out
    assert "error before (nominal)" in captured.out
    assert "restart 2/2" in captured.err
    doc = tomllib.loads(out.read_text())
    assert doc["robot"] == "bioloid-a"
    assert set(doc["servo"]) == {"stiffness_scale", "latency_s"}
    assert set(doc["body"]) == {"torso_com_offset_m"}
    assert len(doc["body"]["torso_com_offset_m"]) == 3
    assert doc["made_by"]["recorded_mass_kg"] and doc["made_by"]["error_after_ticks"] > 0
    # The robot file reader takes it: --robot FILE then plays the identified robot.
    rf = load_robot_file(out)
    p = rf.params(1.7)
    assert p.servo.latency_s == doc["servo"]["latency_s"]
    assert list(p.torso_com_offset_m) == doc["body"]["torso_com_offset_m"]


@pytest.mark.parametrize(
    "case, message",
    [
        ("missing", "cannot read recording"),
        ("params", "--params: unknown parameter 'bogus'"),
        ("bad", "goal_slope"),
        ("restarts", "--restarts"),
    ],
)
def test_bad_input_is_one_line_exit_2(case, message, files, recordings, tmp_path, capsys):
    rec = files[0]
    extra: list[str] = []
    if case == "missing":
        rec = str(tmp_path / "nope.json")
    elif case == "params":
        extra = ["--params", "kp,bogus"]
    elif case == "bad":
        doc = recording_to_dict(recordings[0])
        doc["goal_slope"][0] = 33
        rec = str(tmp_path / "bad.json")
        (tmp_path / "bad.json").write_text(json.dumps(doc))
    elif case == "restarts":
        extra = ["--restarts", "0"]
    assert main(["identify", rec, "--out", str(tmp_path / "r.toml"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "r.toml").exists()
