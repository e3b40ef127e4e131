"""Closed-loop driving in real MuJoCo (steer/drive.py, evogait drive, viz/drive_video.py):
a short drive reaches its goal, bit for bit the same twice and on any worker count, the
timeline it grew keeps the speed cap and joins without a jump, the trials are
robustness' variants, and the command's bad inputs, JSON and video."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from evogait.cli import main
from evogait.errors import InputError
from evogait.robot.params import RobotParams
from evogait.robust import RandomiseConfig, variants
from evogait.robust.stats import wilson_interval
from evogait.steer import builtin_set, speed_cap_rad_s
from evogait.steer.controller import AXES, axis_value
from evogait.steer.drive import (
    LEAD_S,
    STAND_S,
    DriveConfig,
    drive,
    drive_trials,
    summary,
    trial_robots,
)
from evogait.steer.effects import measure_effects
from evogait.steer.timeline import Loop, Ramp

BASE = RobotParams(mass_kg=1.7)
NEAR = DriveConfig((0.3, 0.0), max_time_s=12.0)


@pytest.fixture(scope="module")
def gaits():
    return builtin_set()


@pytest.fixture(scope="module")
def effects(gaits):
    return measure_effects(gaits, BASE)


@pytest.fixture(scope="module")
def near(gaits, effects):
    return drive(gaits, BASE, NEAR, effects)


def test_each_role_moves_its_own_way(gaits, effects):
    # Least move of one plain cycle along each role's way on the nominal robot.
    least = {0: 0.04, 1: 0.04, 2: math.radians(25.0)}
    for role, e in effects.items():
        assert axis_value(e.cycle, role) > least[AXES[role][0]], role
    assert measure_effects(gaits, BASE) == effects  # deterministic


def test_a_near_goal_is_reached(near):
    assert near.reached and near.stopped and not near.fell
    assert near.final_error_m <= NEAR.tolerance_m
    gx, gy = NEAR.goal_xy
    assert near.final_error_m == pytest.approx(
        math.hypot(gx - near.final_xy[0], gy - near.final_xy[1])
    )
    assert near.final_xy == (near.path[-1, 1], near.path[-1, 2])
    assert [r for r, _, _ in near.roles] == ["forward"]
    assert near.decisions[-1][1] == "stop"
    # the start frame: standing at the origin, facing x, at t = 0
    assert np.abs(near.path[0, 1:]).max() < 2e-3
    # it ended after standing STAND_S in the ready pose: its last segment is that hold
    start, _, label = near.timeline.labels()[-1]
    assert label == "stand" and near.time_to_reach_s == pytest.approx(start + STAND_S)
    assert near.time_to_reach_s <= near.time_s <= near.time_to_reach_s + NEAR.chunk_s


def test_same_bits_twice_and_on_any_worker_count(gaits, effects, near):
    again = drive(gaits, BASE, NEAR, effects)
    assert np.array_equal(again.path, near.path) and again.decisions == near.decisions
    cfg = replace(NEAR, max_time_s=4.0)
    robots = trial_robots(BASE, 3, seed=5)
    one = drive_trials(gaits, robots, cfg, effects, num_workers=1)
    two = drive_trials(gaits, robots, cfg, effects, num_workers=2)
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a.path, b.path) and a.decisions == b.decisions
    assert not np.array_equal(one[0].path[-1], one[1].path[-1])  # different robots


def test_the_grown_timeline_keeps_the_speed_cap_and_has_no_jumps(near):
    tl = near.timeline
    assert tl.period_s == NEAR.horizon_s  # fixed while it grew
    assert 0 < tl.peak_speed_rad_s() <= speed_cap_rad_s(NEAR.speed_cap)
    kinds = [type(s) for s in tl.segments]
    assert Ramp in kinds and Loop in kinds
    for prev, seg in zip(tl.segments, tl.segments[1:], strict=False):
        assert np.abs(seg.start_pose - prev.end_pose).max() < 1e-6
    # every segment began at the end of the one before
    ends = [s + g.duration_s for s, g in zip(tl.starts, tl.segments, strict=True)]
    assert np.allclose(tl.starts[1:], ends[:-1], atol=1e-12)
    assert tl.starts[0] == 0.0 and tl.segments[0].duration_s == LEAD_S


def test_a_goal_at_the_start_stops_at_once(gaits, effects):
    r = drive(gaits, BASE, DriveConfig((0.0, 0.0)), effects)
    assert r.reached and r.roles == () and [d[1] for d in r.decisions] == ["stop"]
    assert r.time_s == pytest.approx(LEAD_S + STAND_S, abs=0.1)


def test_the_max_time_ends_a_drive(gaits, effects):
    r = drive(gaits, BASE, DriveConfig((3.0, 0.0), max_time_s=3.0), effects)
    assert not r.reached and not r.stopped and r.time_to_reach_s is None
    assert 3.0 <= r.time_s <= 3.0 + NEAR.chunk_s + 0.02


def test_trials_are_the_robustness_variants():
    assert trial_robots(BASE, None, 7) == [BASE]
    assert trial_robots(BASE, 4, 7) == variants((7, 0, 0), 4, RandomiseConfig(), BASE)


def test_summary_by_hand(near):
    a = replace(near, reached=False, time_to_reach_s=None, final_error_m=0.5, fell=True)
    b = replace(near, final_error_m=0.1, time_to_reach_s=10.0)
    s = summary([near, a, b])
    assert (s["trials"], s["reached"], s["falls"]) == (3, 2, 1)
    assert s["reached_wilson_lo"] == wilson_interval(2, 3)[0]
    assert s["median_final_error_m"] == pytest.approx(0.1)
    assert s["median_time_to_reach_s"] == pytest.approx((near.time_to_reach_s + 10.0) / 2)


def test_bad_configs():
    with pytest.raises(InputError, match="goal"):
        DriveConfig((math.nan, 0.0))
    with pytest.raises(InputError, match="max_time"):
        DriveConfig((1.0, 0.0), max_time_s=0.0)
    with pytest.raises(InputError, match="tolerance"):
        DriveConfig((1.0, 0.0), tolerance_m=-1.0)


# --------------------------------------------------------------------- CLI
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--goal", "1;2"], "--goal"),
        (["--goal", "1"], "--goal"),
        (["--goal", "nan,1"], "--goal"),
        (["--goal", "1,inf"], "--goal"),
        (["--goal", "1e3,0"], "--goal"),
        (["--goal", "1,1", "--port", "/dev/null"], "not both"),
        ([], "--goal"),
        (["--goal", "1,1", "--keys", "up*2"], "--keys"),
        (["--port", "/dev/null", "--trials", "2"], "--trials"),
        (["--goal", "1,1", "--video", "out.gif"], ".mp4"),
        (["--goal", "1,1", "--set", "nope.toml"], "nope.toml"),
        (["--goal", "1,1", "--mass", "nan"], "--mass"),
    ],
)
def test_bad_input_is_one_line_and_status_2(capsys, tmp_path, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    code = main(["drive", *args])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and out == ""
    assert len(lines) == 1 and lines[0].startswith("evogait: error: ") and needle in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_json_of_one_trial(capsys):
    code = main(["drive", "--goal", "0.3,0", "--trials", "1", "--seed", "3", "--max-time", "10",
                 "--json"])  # fmt: skip
    out, _ = capsys.readouterr()
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {
        "goal_m", "set", "robot", "mass_kg", "max_time_s", "tolerance_m", "trials", "seed",
        "ranges", "effects", "summary", "per_trial", "video",
    }  # fmt: skip
    assert doc["goal_m"] == [0.3, 0.0] and doc["mass_kg"] == 1.7 and doc["seed"] == 3
    assert doc["ranges"] == "default"
    (trial,) = doc["per_trial"]
    assert set(trial) == {
        "reached", "stopped", "fell", "final_x_m", "final_y_m", "final_error_m",
        "lateral_error_m", "time_s", "time_to_reach_s", "roles", "num_decisions", "path",
    }  # fmt: skip
    s = doc["summary"]
    assert s["trials"] == 1 and s["reached"] == int(trial["reached"])
    assert s["median_final_error_m"] == trial["final_error_m"]
    assert trial["final_error_m"] == pytest.approx(
        math.hypot(0.3 - trial["final_x_m"], trial["final_y_m"])
    )
    assert trial["path"][-1][0] <= trial["time_s"]
    assert set(doc["effects"]) == set(AXES) and len(doc["effects"]["forward"]) == 4
    # the trial is trial 0 of seed 3: the same numbers as the library's drive
    gaits = builtin_set()
    robot = trial_robots(BASE, 1, 3)[0]
    again = drive(
        gaits, robot, DriveConfig((0.3, 0.0), max_time_s=10.0), measure_effects(gaits, BASE)
    )
    assert again.final_error_m == trial["final_error_m"] and again.time_s == trial["time_s"]


# ------------------------------------------------------------------- video
def test_video_marks_the_goal_and_the_path(near, tmp_path):
    import mujoco

    from evogait.robot.build import build_model
    from evogait.viz.drive_video import HIDDEN_Z_M, drive_clip
    from evogait.viz.video import Clip, read_video, write_video

    clip = drive_clip(near, BASE, "near", NEAR.tolerance_m)
    model, data = clip.model, mujoco.MjData(clip.model)
    last = clip.qpos.shape[0] - 1
    data.qpos[:] = clip.qpos[last]
    mujoco.mj_kinematics(model, data)
    x0, y0, _ = near.origin
    assert data.body("goal").xpos[:2] == pytest.approx((x0 + 0.3, y0), abs=0.02)
    # at the end every path mark lies on the floor on P's path; at the start only the first
    path = near.traj.p_pos[:, :2]
    for k in range(3):
        mark = data.body(f"path{k}").xpos
        assert mark[2] > 0 and np.hypot(*(path - mark[:2]).T).min() < 1e-9
    data.qpos[:] = clip.qpos[0]
    mujoco.mj_kinematics(model, data)
    assert data.body("path0").xpos[2] > 0 and data.body("path1").xpos[2] == pytest.approx(
        HIDDEN_Z_M
    )
    # rendered: green goal pixels that the plain model's frame lacks
    short = replace(clip, qpos=clip.qpos[-3:])
    plain = Clip(build_model(BASE), short.qpos[:, : build_model(BASE).nq], short.sample_dt, "plain")
    kw = {"azimuth": -30.0, "elevation": -30.0, "distance": 1.5}
    write_video(tmp_path / "marked.mp4", [short], **kw)
    write_video(tmp_path / "plain.mp4", [plain], **kw)

    def green(path) -> int:  # noqa: ANN001
        _, frames = read_video(path)
        f = frames[0].astype(int)
        return int(((f[..., 1] > f[..., 0] + 40) & (f[..., 1] > f[..., 2] + 40)).sum())

    assert green(tmp_path / "marked.mp4") > 200 and green(tmp_path / "plain.mp4") < 20


def test_cli_video(tmp_path, capsys):
    out = tmp_path / "drive.mp4"
    assert main(["drive", "--goal", "0.02,0", "--video", str(out)]) == 0
    text, _ = capsys.readouterr()
    assert "reached 1/1" in text and str(out) in text
    from evogait.viz.video import read_video

    meta, frames = read_video(out)
    assert frames.shape[0] >= 20 and meta["size"] == (480, 360)
    assert [p.name for p in tmp_path.iterdir()] == ["drive.mp4"]  # no temporary left
    assert main(["drive", "--goal", "0.02,0", "--video", str(out)]) == 2  # exists: no --force
