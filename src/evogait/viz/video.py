"""MP4 videos of simulated gaits, rendered offscreen with a camera that follows the robot.

Frames are rebuilt from a ``Trajectory`` without simulating again: P is the torso body's
origin and ``torso_quat`` its orientation, so (p_pos, torso_quat, joint angles) is the
whole configuration; ``trajectory_qpos`` maps it into the model's qpos. Several clips
play side by side in one video (e.g. original | evolved), each with a caption; a clip
that ends early (a fall) holds its last frame. Encoding uses the ffmpeg shipped with
``imageio-ffmpeg`` (H.264, yuv420p, plays in browsers).
"""

from __future__ import annotations

import copy
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evogait.viz import gl

gl.select_backend()  # before mujoco is imported anywhere in this process, if possible

import mujoco  # noqa: E402

from evogait.robot import pose, robot_of_model  # noqa: E402

ProgressFn = Callable[[str, int, int], None]
"""progress_fn(task, done, total): called while long work runs."""

DEFAULT_FPS = 25  # every 2nd sample of the 20 ms record: no interpolation needed
PANEL_SIZE = (480, 360)  # (width, height) of one clip; software GL renders ~80 panels/s


@dataclass(frozen=True)
class Clip:
    """One panel of a video: a model and its configuration at each recorded sample."""

    model: mujoco.MjModel
    qpos: np.ndarray
    """(N, nq) configurations, one per sample."""
    sample_dt: float
    """Time between samples in s (the trajectory's record step)."""
    title: str
    """First caption line, e.g. 'original gait, 1.70 kg'."""
    fall_time_s: float | None = None
    """Shown in the caption once reached."""
    distance_m: np.ndarray | None = None
    """(N,) distance of P from its start per sample, shown in the caption if given."""

    @property
    def duration_s(self) -> float:
        return (self.qpos.shape[0] - 1) * self.sample_dt


def trajectory_qpos(model: mujoco.MjModel, traj) -> np.ndarray:
    """Full qpos of each trajectory sample: root = (p_pos, torso_quat), joints by ID.

    Args:
      model: the model the trajectory was simulated on.
      traj: evogait.sim.trajectory.Trajectory.

    Returns:
      (N, nq) array.
    """
    root = model.joint("root").qposadr[0]
    q = np.tile(model.qpos0, (traj.num_samples, 1))
    q[:, root : root + 3] = traj.p_pos
    quat = np.asarray(traj.torso_quat, dtype=float)
    q[:, root + 3 : root + 7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    q[:, pose.qpos_index(model)] = traj.qpos
    return q


def clip_of(model: mujoco.MjModel, traj, title: str, fall_time_s: float | None = None) -> Clip:
    """A Clip from a trajectory (sample step taken from its time axis)."""
    dt = float(traj.time_s[1] - traj.time_s[0]) if traj.num_samples > 1 else 0.02
    d = np.asarray(traj.p_pos)[:, :2] - np.asarray(traj.p_pos)[0, :2]
    return Clip(model, trajectory_qpos(model, traj), dt, title, fall_time_s, np.hypot(*d.T))


def _smoothed_lookat(qpos: np.ndarray, window: int) -> np.ndarray:
    """Moving average of the root's x, y (so the camera does not shake with the sway)."""
    xy = qpos[:, 0:2]
    if window <= 1 or xy.shape[0] < 2:
        return xy.copy()
    pad = np.pad(xy, ((window // 2, window - 1 - window // 2), (0, 0)), mode="edge")
    kernel = np.ones(window) / window
    return np.stack([np.convolve(pad[:, k], kernel, mode="valid") for k in range(2)], axis=1)


class _Panel:
    """Renders one clip's frames with a tracking camera."""

    def __init__(
        self,
        clip: Clip,
        size: tuple[int, int],
        azimuth: float,
        elevation: float,
        distance: float,
        shadows: bool,
    ):
        self.clip = clip
        self.data = mujoco.MjData(clip.model)
        model = clip.model
        if not shadows:
            # 4x multisampling triples the cost of software GL; render on a copy without it.
            model = copy.deepcopy(model)
            model.vis.quality.offsamples = 0
        self.renderer = gl.make_renderer(model, size[1], size[0])
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = azimuth, elevation
        self.camera.distance = distance
        # Look at a fixed height: following P's z would hide the bobbing and a fall.
        self.data.qpos[:] = clip.qpos[0]
        mujoco.mj_kinematics(clip.model, self.data)
        tracked_site = robot_of_model(clip.model).tracked_site
        self.lookat_z = 0.75 * float(self.data.site(tracked_site).xpos[2])
        self.lookat_xy = _smoothed_lookat(clip.qpos, max(1, int(round(0.6 / clip.sample_dt))))
        self.shadows = shadows
        self._last: tuple[int, np.ndarray] | None = None

    def frame(self, index: int) -> np.ndarray:
        index = min(index, self.clip.qpos.shape[0] - 1)
        if self._last is not None and self._last[0] == index:
            return self._last[1]  # clip has ended: hold the last frame without re-rendering
        self.data.qpos[:] = self.clip.qpos[index]
        mujoco.mj_kinematics(self.clip.model, self.data)
        mujoco.mj_camlight(self.clip.model, self.data)  # light poses (else the sun is unlit)
        self.camera.lookat[:] = (*self.lookat_xy[index], self.lookat_z)
        self.renderer.update_scene(self.data, self.camera)
        if not self.shadows:  # shadows and reflections cost 2x in software GL
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        img = self.renderer.render().copy()
        self._last = (index, img)
        return img

    def close(self) -> None:
        self.renderer.close()


def _caption(img: np.ndarray, lines: Sequence[tuple[str, tuple[int, int, int]]]) -> np.ndarray:
    """Draw caption lines top-left on a translucent box."""
    from PIL import Image, ImageDraw, ImageFont

    h = img.shape[0]
    size = max(12, h // 22)
    font = ImageFont.load_default(size=size)
    im = Image.fromarray(img).convert("RGBA")
    overlay = Image.new("RGBA", im.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(overlay)
    width = max(draw.textlength(text, font=font) for text, _ in lines)
    pad = size // 2
    draw.rectangle(
        [0, 0, width + 2 * pad, len(lines) * (size + 4) + 2 * pad - 4], fill=(255, 255, 255, 190)
    )
    for k, (text, colour) in enumerate(lines):
        draw.text((pad, pad + k * (size + 4)), text, font=font, fill=(*colour, 255))
    return np.asarray(Image.alpha_composite(im, overlay).convert("RGB"))


def frame_indices(clip: Clip, fps: float, num_frames: int) -> np.ndarray:
    """Sample index shown in each video frame (nearest sample; held after the clip ends)."""
    t = np.arange(num_frames) / fps
    return np.minimum(np.rint(t / clip.sample_dt).astype(int), clip.qpos.shape[0] - 1)


def write_video(
    path: str | Path,
    clips: Sequence[Clip],
    fps: float = DEFAULT_FPS,
    panel_size: tuple[int, int] = PANEL_SIZE,
    azimuth: float = 135.0,
    elevation: float = -12.0,
    distance: float = 0.85,
    shadows: bool = False,
    progress_fn: ProgressFn | None = None,
) -> dict:
    """Render clips side by side into an MP4, real time, each with a caption.

    Args:
      path: output .mp4 path.
      clips: panels from left to right; the video lasts as long as the longest.
      fps: frames per second (25 shows every 2nd 20 ms sample).
      panel_size: (width, height) of one panel in pixels, both even.
      azimuth, elevation: tracking camera angles in degrees (MuJoCo convention;
        135 looks from front-right of a robot walking along +x).
      distance: camera distance from the robot in m.
      shadows: render shadows, reflections and anti-aliasing (3-5x slower without a GPU).
      progress_fn: progress_fn("render video", frames_done, num_frames).

    Returns:
      {'path', 'num_frames', 'fps', 'width', 'height', 'duration_s'}.
      Raises gl.RenderError (one line) when no offscreen OpenGL works.
    """
    if not clips:
        raise ValueError("no clips to render")
    w, h = (int(v) for v in panel_size)
    if w % 2 or h % 2:
        raise ValueError(f"panel size must be even, got {w}x{h}")
    kw = {
        "fps": fps,
        "panel_size": (w, h),
        "azimuth": azimuth,
        "elevation": elevation,
        "distance": distance,
        "shadows": shadows,
    }
    try:
        return _write_here(path, clips, progress_fn=progress_fn, **kw)
    except gl.RenderError:
        # This process's MuJoCo was imported with a backend that cannot render (MUJOCO_GL
        # is read at import); a child process can still pick EGL or OSMesa.
        backend = None if gl.has_display() else gl.working_backend()
        if backend is None:
            raise
        return _write_in_child(path, clips, backend, progress_fn, kw)


def _write_here(
    path, clips, fps, panel_size, azimuth, elevation, distance, shadows, progress_fn
) -> dict:
    import imageio_ffmpeg

    w, h = panel_size
    duration = max(c.duration_s for c in clips)
    num_frames = int(np.floor(duration * fps + 1e-9)) + 1
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # ffmpeg writes a temp file beside it (its suffix names the format), renamed over
    # `path` only when the video is whole: a kill mid-render leaves no partial video.
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}"
    )
    os.close(fd)
    panels: list[_Panel] = []
    try:
        for c in clips:
            panels.append(_Panel(c, (w, h), azimuth, elevation, distance, shadows))
        index = [frame_indices(c, fps, num_frames) for c in clips]
        writer = imageio_ffmpeg.write_frames(
            tmp,
            (w * len(clips), h),
            fps=fps,
            codec="libx264",
            quality=7,
            macro_block_size=2,
            ffmpeg_log_level="error",
        )
        writer.send(None)
        try:
            for k in range(num_frames):
                imgs = []
                for c, p, idx in zip(clips, panels, index, strict=True):
                    t = idx[k] * c.sample_dt
                    now = f"t = {t:5.2f} s"
                    if c.distance_m is not None:
                        now += f",  distance {c.distance_m[idx[k]]:.2f} m"
                    lines = [(c.title, (20, 20, 20)), (now, (20, 20, 20))]
                    if c.fall_time_s is not None and t >= c.fall_time_s - 1e-9:
                        lines.append((f"fell at {c.fall_time_s:.2f} s", (200, 0, 0)))
                    imgs.append(_caption(p.frame(int(idx[k])), lines))
                writer.send(np.ascontiguousarray(np.concatenate(imgs, axis=1)))
                if progress_fn is not None and (k % 25 == 0 or k == num_frames - 1):
                    progress_fn("render video", k + 1, num_frames)
        finally:
            writer.close()
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)
        for p in panels:
            p.close()
    return {
        "path": str(path),
        "num_frames": num_frames,
        "fps": fps,
        "width": w * len(clips),
        "height": h,
        "duration_s": duration,
    }


def _write_in_child(path, clips: Sequence[Clip], backend: str, progress_fn, kw: dict) -> dict:
    """Render in ``python -m evogait.viz.video JOB_DIR`` with MUJOCO_GL=backend."""
    import json
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory(prefix="evogait-video-") as tmp:
        job = Path(tmp)
        meta = []
        for i, c in enumerate(clips):
            mujoco.mj_saveModel(c.model, str(job / f"model{i}.mjb"), None)
            if c.distance_m is None:
                np.savez(job / f"clip{i}.npz", qpos=c.qpos)
            else:
                np.savez(job / f"clip{i}.npz", qpos=c.qpos, distance_m=c.distance_m)
            meta.append({"sample_dt": c.sample_dt, "title": c.title, "fall_time_s": c.fall_time_s})
        spec = {"path": str(Path(path).resolve()), "clips": meta, **kw}
        (job / "job.json").write_text(json.dumps(spec))
        env = {**os.environ, "MUJOCO_GL": backend}
        env.pop("PYOPENGL_PLATFORM", None)
        proc = subprocess.Popen(
            [sys.executable, "-m", "evogait.viz.video", str(job)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert proc.stdout is not None
        for line in proc.stdout:
            parts = line.split()
            if len(parts) == 3 and parts[0] == "progress" and progress_fn is not None:
                progress_fn("render video", int(parts[1]), int(parts[2]))
        err = proc.stderr.read() if proc.stderr else ""
        if proc.wait() != 0:
            last = (err.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
            raise gl.RenderError(f"rendering with MUJOCO_GL={backend} failed: {last[:200]}")
        return json.loads((job / "result.json").read_text())


def _child_main(job_dir: str) -> int:
    import json

    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    clips = []
    for i, m in enumerate(spec.pop("clips")):
        arrays = np.load(job / f"clip{i}.npz")
        model = mujoco.MjModel.from_binary_path(str(job / f"model{i}.mjb"))
        dist = arrays["distance_m"] if "distance_m" in arrays.files else None
        clips.append(
            Clip(model, arrays["qpos"], m["sample_dt"], m["title"], m["fall_time_s"], dist)
        )
    path = spec.pop("path")
    spec["panel_size"] = tuple(spec["panel_size"])

    def report(task: str, done: int, total: int) -> None:
        print(f"progress {done} {total}", flush=True)

    try:
        info = _write_here(path, clips, progress_fn=report, **spec)
    except gl.RenderError as exc:
        print(exc, file=sys.stderr)
        return 1
    (job / "result.json").write_text(json.dumps(info))
    return 0


def render_gait_video(
    gait,
    path: str | Path,
    mass_kg: float,
    num_cycles: int = 5,
    title: str = "gait",
    progress_fn: ProgressFn | None = None,
    **video_kw,
) -> dict:
    """Simulate one gait on its robot (default scenario at ``mass_kg``), render it to ``path``.

    Returns:
      write_video's dict plus 'metrics' (``score.score`` of the rollout, default weights).
    """
    from evogait.robot.build import render_model
    from evogait.score import simulate_and_score
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    scenario = Scenario.for_robot(mass_kg, robot=gait.robot, num_cycles=num_cycles)
    if progress_fn is not None:
        progress_fn("simulate", 0, 1)
    with Simulator() as sim:
        (scored,) = simulate_and_score(sim, [gait], scenario)
    metrics = scored.metrics
    if progress_fn is not None:
        progress_fn("simulate", 1, 1)
    model = render_model(scenario.robot)  # with the Bioloid meshes (robot/meshes.py)
    clip = clip_of(model, scored.traj, f"{title}, {mass_kg:.2f} kg", metrics["time_to_fall_s"])
    info = write_video(path, [clip], progress_fn=progress_fn, **video_kw)
    return {**info, "metrics": metrics}


def read_video(path: str | Path) -> tuple[dict, np.ndarray]:
    """Decode an MP4 back to frames (for tests and checks).

    Returns:
      (ffmpeg metadata incl. 'size' and 'fps', frames (n, height, width, 3) uint8).
    """
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(b, dtype=np.uint8).reshape(h, w, 3) for b in reader]
    return meta, np.stack(frames) if frames else np.zeros((0, h, w, 3), np.uint8)


if __name__ == "__main__":
    sys.exit(_child_main(sys.argv[1]))
