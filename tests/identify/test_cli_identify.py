"""``evogait identify``: the table, the robot file, one-line refusals."""

from __future__ import annotations

import json
import re
import time
import tomllib

import numpy as np
import pytest
from ground_truth import NOMINAL, TRUTH

from evogait.cli import main
from evogait.identify import synthetic
from evogait.identify.replay import replay_error, segments
from evogait.recording import Recording, recording_to_dict, save_recording
from evogait.robot.file import load_robot_file
from evogait.sim.rollout import Simulator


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


@pytest.fixture(scope="module")
def short_recordings():
    """One-slope step tests (about 60 ms a replay) of TRUTH and of the nominal robot."""
    truth = synthetic.step_recording(np.random.default_rng(2), TRUTH, slopes=(32,))
    nominal = synthetic.step_recording(np.random.default_rng(3), NOMINAL, slopes=(32,))
    return {"truth": truth, "nominal": nominal}


@pytest.mark.parametrize(
    "robot, params, max_evals",
    [
        ("truth", "kp,latency", "6"),  # the fit beats the nominal start
        ("nominal", "kp,latency", "2"),  # nothing beats it: the nominal values are written
        ("truth", "latency", "6"),  # the bounded 1-D search
        ("nominal", "latency", "1"),
    ],
)
def test_the_written_robot_replays_to_the_printed_error(
    short_recordings, tmp_path, capsys, robot, params, max_evals
):
    rec = short_recordings[robot]
    path = save_recording(rec, tmp_path / "rec.json")
    out = tmp_path / "robot.toml"
    argv = ["identify", str(path), "--params", params, "--out", str(out)]
    assert main([*argv, "--restarts", "2", "--max-evals", max_evals]) == 0
    printed = re.search(r"error after \(fitted\): +([0-9.]+) ticks", capsys.readouterr().out)
    before = tomllib.loads(out.read_text())["made_by"]
    p = load_robot_file(out).params(rec.mass_kg)
    with Simulator(num_threads=1) as sim:
        replayed = replay_error(sim, segments(rec), p)
        nominal = replay_error(sim, segments(rec), NOMINAL)
    assert replayed == before["error_after_ticks"]
    assert f"{replayed:.3f}" == printed.group(1)
    assert before["error_before_ticks"] == nominal and replayed <= nominal
    if robot == "nominal" and params == "kp,latency":  # a tiny budget finds nothing better
        assert replayed == nominal and p == NOMINAL


def _argv(tmp_path, rec_path, out, *extra):
    return ["identify", rec_path, "--params", "latency", "--max-evals", "1", "--restarts", "1",
            "--out", str(out), *extra]  # fmt: skip


@pytest.mark.parametrize("case", ["exists", "input", "input-force", "run-dir", "no-folder"])
def test_outputs_are_refused_before_any_work(short_recordings, tmp_path, capsys, case):
    rec_path = save_recording(short_recordings["nominal"], tmp_path / "rec.json")
    rec_text = rec_path.read_text()
    out, extra = tmp_path / "robot.toml", []
    if case == "exists":
        out.write_text("keep me\n")
        needle = "exists; pass --force"
    elif case.startswith("input"):
        out, extra = rec_path, (["--force"] if case == "input-force" else [])
        needle = "is an input of this command"
    elif case == "run-dir":
        (tmp_path / "run").mkdir()
        (tmp_path / "run" / "config.json").write_text('{"stages": []}')  # a run's config
        out, extra = tmp_path / "run" / "robot.toml", ["--force"]
        needle = "lies among the files of run directory"
    else:
        out = tmp_path / "missing" / "robot.toml"
        needle = "does not exist"
    assert main(_argv(tmp_path, str(rec_path), out, *extra)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err  # no progress line: refused first
    assert rec_path.read_text() == rec_text
    if case == "exists":
        assert out.read_text() == "keep me\n"
    elif not case.startswith("input"):
        assert not out.exists()


def test_force_replaces_an_existing_robot_file(short_recordings, tmp_path, capsys):
    rec_path = save_recording(short_recordings["nominal"], tmp_path / "rec.json")
    out = tmp_path / "robot.toml"
    out.write_text("old\n")
    assert main(_argv(tmp_path, str(rec_path), out, "--force")) == 0
    assert load_robot_file(out).robot == "bioloid-a"
    assert not [p for p in tmp_path.iterdir() if p.name not in {"rec.json", "robot.toml"}]


@pytest.mark.parametrize(
    "last_sample_s, needle",
    [
        (1e9, "sample_t_s: must be times 0..86400 s"),
        (86_400.0, "a replay would simulate 86400.3 s in 1 segment(s); at most 3600 s"),
        (5_000.0, "a replay would simulate 5000.3 s"),
    ],
)
def test_a_recording_asking_for_hours_is_refused_at_once(tmp_path, capsys, last_sample_s, needle):
    doc = recording_to_dict(
        Recording(
            robot="bioloid-a", kind="step", servo_ids=(13,), sampled_ids=(13,),
            goal_t_s=np.array([0.0]), goal_ticks=np.array([[300]]), goal_slope=np.array([32]),
            sample_t_s=np.array([[0.5]]), position_ticks=np.array([[300]]), mass_kg=1.7,
        )
    )  # fmt: skip
    doc["sample_t_s"].append([last_sample_s])
    doc["position_ticks"].append([300])
    path = tmp_path / "rec.json"
    path.write_text(json.dumps(doc))
    assert len(path.read_bytes()) < 1024
    out = tmp_path / "robot.toml"
    start = time.monotonic()
    assert main(_argv(tmp_path, str(path), out)) == 2
    assert time.monotonic() - start < 5.0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and str(path) in err[0], err
    assert not out.exists()


def test_too_many_recordings_to_name_are_refused_before_the_fit(short_recordings, tmp_path, capsys):
    # The robot file names every recording; one that cannot hold them all used to fail
    # only when it was written, after the whole fit.
    folder = tmp_path
    for _ in range(9):
        folder = folder / ("d" * 200)
    folder.mkdir(parents=True)
    rec_path = str(save_recording(short_recordings["nominal"], folder / "rec.json"))
    start = time.process_time()
    argv = _argv(tmp_path, rec_path, tmp_path / "robot.toml")
    assert main([argv[0], *[rec_path] * 599, *argv[1:]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "600 recordings are too many to name" in err[0], err
    assert time.process_time() - start < 30 and not (tmp_path / "robot.toml").exists()
