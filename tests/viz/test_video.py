"""Videos: exact configurations, frame count and size, frames that show the robot."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from evogait.gait import original_gait
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.sim.rollout import simulate
from evogait.sim.scenario import Scenario
from evogait.viz import video


@pytest.fixture(scope="module")
def rollout():
    robot = RobotParams(mass_kg=0.58)
    (traj,) = simulate([original_gait(seconds_per_phase=0.3)], Scenario(robot=robot, num_cycles=1))
    return build_model(robot), traj


def test_trajectory_qpos_reproduces_the_simulated_bodies(rollout):
    """P is the torso origin, so (p_pos, torso_quat, joints) is the whole configuration."""
    model, traj = rollout
    qpos = video.trajectory_qpos(model, traj)
    assert qpos.shape == (traj.num_samples, model.nq)
    data = mujoco.MjData(model)
    for k in range(0, traj.num_samples, 10):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        for side, site in enumerate(("r_sole_centre", "l_sole_centre")):
            np.testing.assert_allclose(data.site(site).xpos, traj.sole_pos[k, side], atol=1e-9)
        np.testing.assert_allclose(data.site("p").xpos, traj.p_pos[k], atol=1e-12)


def _short(clip: video.Clip, num_samples: int) -> video.Clip:
    return replace(clip, qpos=clip.qpos[:num_samples], distance_m=clip.distance_m[:num_samples])


def test_video_has_the_frames_size_and_shows_the_robot(rollout, tmp_path):
    model, traj = rollout
    clip = video.clip_of(model, traj, "original, 0.58 kg")
    long, short = _short(clip, 51), replace(_short(clip, 26), title="short", fall_time_s=0.3)
    calls = []
    info = video.write_video(
        tmp_path / "v.mp4",
        [long, short],
        fps=25,
        panel_size=(320, 240),
        progress_fn=lambda *a: calls.append(a),
    )
    # 1.0 s at 25 fps: frames at 0, 0.04, ..., 1.0 s.
    assert info["num_frames"] == 26 and (info["width"], info["height"]) == (640, 240)
    assert calls[-1] == ("render video", 26, 26)
    meta, frames = video.read_video(tmp_path / "v.mp4")
    assert frames.shape == (26, 240, 640, 3)
    assert meta["fps"] == pytest.approx(25)
    for f in frames[[0, 13, 25]]:
        for panel in (f[:, :320], f[:, 320:]):
            assert panel.std() > 20  # not blank
            sky = panel[5:40, 250:315].reshape(-1, 3).astype(int)  # top right, no caption
            assert (sky[:, 2] > sky[:, 0] + 20).all()  # blue sky
            middle = panel[60:220, 100:220].reshape(-1, 3).astype(int)
            dark = (middle.max(axis=1) < 80).mean()  # the robot's black servos
            assert dark > 0.01, "no robot in the middle of the panel"
            assert (sky.max(axis=1) < 80).mean() == 0
    # The left clip moves; the right one (ended at 0.5 s) holds its last frame.
    left, right = frames[:, :, :320].astype(int), frames[:, :, 320:].astype(int)
    assert np.abs(left[25] - left[13]).mean() > 1.0
    assert np.abs(right[25] - right[13])[60:].mean() < 1.0


def test_a_video_is_replaced_whole_or_not_at_all(rollout, tmp_path):
    """Rendered into a temp file beside it and renamed when whole: an interrupted render
    leaves the old video as it was and no partial or temp file."""
    model, traj = rollout
    clip = _short(video.clip_of(model, traj, "original"), 26)
    path = tmp_path / "v.mp4"
    video.write_video(path, [clip], fps=25, panel_size=(160, 120))
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]  # no temp left
    before = path.read_bytes()

    def interrupt(task: str, done: int, total: int) -> None:
        if done > 1:  # after the first frames went to ffmpeg
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        video.write_video(path, [_short(clip, 20)], fps=25, panel_size=(160, 120),
                          progress_fn=interrupt)  # fmt: skip
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]


def test_clip_longer_than_another_sets_the_length(rollout):
    model, traj = rollout
    clip = video.clip_of(model, traj, "x")
    idx = video.frame_indices(clip, 25, 200)
    assert idx[0] == 0 and idx[1] == 2 and idx[-1] == traj.num_samples - 1


def test_no_working_backend_gives_one_line(tmp_path):
    """EGL broken (no vendor library) and no OSMesa: one line naming both, exit 2."""
    if _has_osmesa():
        pytest.skip("OSMesa is installed here, so rendering would still work")
    env = {
        k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")
    }
    env["__EGL_VENDOR_LIBRARY_FILENAMES"] = str(tmp_path / "none.json")  # glvnd finds no EGL
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "evogait.cli",
            "video",
            "original",
            "--out",
            str(tmp_path / "x.mp4"),
            "--cycles",
            "1",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()  # progress lines, then the error
    errors = [ln for ln in lines if "error" in ln.lower() or "Traceback" in ln]
    assert errors == [lines[-1]], res.stderr
    assert lines[-1].startswith("evogait: error: cannot render offscreen")
    assert "egl:" in lines[-1] and "osmesa:" in lines[-1]
    assert not (tmp_path / "x.mp4").exists()


def test_renders_in_a_child_when_this_process_cannot(rollout, tmp_path):
    """mujoco imported before MUJOCO_GL was set (GLFW, no display): a child renders."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")
    }
    code = (
        "import warnings; warnings.simplefilter('ignore')\n"
        "import mujoco, sys\n"  # first: MuJoCo picks GLFW, which has no display
        "from evogait.viz import video\n"
        "from evogait.gait import original_gait\n"
        "from evogait.robot.build import build_model\n"
        "from evogait.robot.params import RobotParams\n"
        "from evogait.sim.rollout import simulate\n"
        "from evogait.sim.scenario import Scenario\n"
        "robot = RobotParams(mass_kg=0.58)\n"
        "sc = Scenario(robot=robot, num_cycles=1)\n"
        "(t,) = simulate([original_gait(seconds_per_phase=0.3)], sc)\n"
        "c = video.clip_of(build_model(robot), t, 'x')\n"
        "from dataclasses import replace\n"
        "c = replace(c, qpos=c.qpos[:11], distance_m=c.distance_m[:11])\n"
        "info = video.write_video(sys.argv[1], [c], panel_size=(160, 120))\n"
        "print(info['num_frames'])\n"
    )
    out = tmp_path / "child.mp4"
    res = subprocess.run(
        [sys.executable, "-c", code, str(out)], env=env, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "6"
    _, frames = video.read_video(out)
    assert frames.shape == (6, 120, 160, 3) and frames.std() > 20


def _has_osmesa() -> bool:
    import ctypes.util

    return ctypes.util.find_library("OSMesa") is not None


def test_backend_is_chosen_before_mujoco_loads():
    env = {
        k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")
    }
    code = "import os; from evogait.viz import video; print(os.environ.get('MUJOCO_GL'))"
    res = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() in ("egl", "osmesa")
