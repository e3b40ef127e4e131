"""The Gymnasium environment refuses what the command line refuses, in one line.

Every constructor option (through the class and through ``gym.make`` of both versions),
every action mode's ``step``, ``reset(options=...)`` and the episode's order (``step``
before ``reset``, after termination, after truncation) with the inputs that used to
crash, hang, abort or be silently accepted, and their valid neighbours. Each bad input
raises an ``InputError`` (``ResetNeeded`` for the order) whose message is one line, before
anything is simulated. Also: v1's zero action stands where v0's falls, and ``render()``
works headless without ``MUJOCO_GL`` set.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import gymnasium as gym
import numpy as np
import pytest

import evogait.envs  # noqa: F401 - registers the environments
from evogait.envs.walk import BioloidWalkEnv
from evogait.errors import InputError
from evogait.fitness import FitnessConfig
from evogait.robot import pose
from evogait.robot.params import RobotParams

V0, V1 = "evogait/BioloidWalk-v0", "evogait/BioloidWalk-v1"
NAN, INF = float("nan"), float("inf")
J = 18
DT = RobotParams().sim_dt  # the physics step, 2.5 ms
READY = pose.ready_pose_rad(RobotParams().spec)

pytestmark = pytest.mark.filterwarnings("ignore:.*out of date:DeprecationWarning")


def one_line(exc: BaseException) -> str:
    """The error's message, asserted to be one non-empty line (no traceback, no table)."""
    text = str(exc)
    assert text and "\n" not in text, repr(text)
    assert "validation error" not in text and "pydantic" not in text, text
    return text


def make(entry: str, **kw):
    """An environment through ``entry``: the class, or ``gym.make`` of v0 or v1."""
    if entry == "class":
        return BioloidWalkEnv(**kw)
    return gym.make({"make-v0": V0, "make-v1": V1}[entry], **kw)


ENTRIES = ["class", "make-v0", "make-v1"]

BAD_OPTIONS = {
    # name: (constructor options, a word the message names)
    "mass-nan": ({"mass_kg": NAN}, "mass_kg"),
    "mass-negative": ({"mass_kg": -1.0}, "mass_kg"),
    "mass-inf": ({"mass_kg": INF}, "mass_kg"),
    "mass-1e9": ({"mass_kg": 1e9}, "mass_kg"),
    "mass-zero": ({"mass_kg": 0.0}, "mass_kg"),
    "mass-below-0.1": ({"mass_kg": 0.09}, "mass_kg"),
    "mass-text": ({"mass_kg": "2"}, "mass_kg"),
    "mass-bool": ({"mass_kg": True}, "mass_kg"),
    "speed-nan": ({"moving_speed": NAN}, "moving_speed"),
    "speed-negative": ({"moving_speed": -1}, "moving_speed"),
    "speed-1024": ({"moving_speed": 1024}, "moving_speed"),
    "speed-fraction": ({"moving_speed": 1.5}, "moving_speed"),
    "pose-nan": ({"init_pose": [NAN] + [0.0] * (J - 1)}, "init_pose[0]"),
    "pose-inf-last": ({"init_pose": [0.0] * (J - 1) + [INF]}, f"init_pose[{J - 1}]"),
    "pose-short": ({"init_pose": [0.0] * (J - 1)}, "init_pose"),
    "pose-long": ({"init_pose": [0.0] * (J + 1)}, "init_pose"),
    "pose-2d": ({"init_pose": [[0.0] * J]}, "init_pose"),
    "pose-scalar": ({"init_pose": 0.0}, "init_pose"),
    "pose-text": ({"init_pose": ["a"] * J}, "init_pose"),
    "fitness-unknown-key": ({"fitness": {"enrgy": 0.01}}, "enrgy"),
    "fitness-bad-type": ({"fitness": {"energy": "x"}}, "energy"),
    "fitness-nan": ({"fitness": {"energy": NAN}}, "energy"),
    "fitness-bad-choice": ({"fitness": {"distance": "far"}}, "distance"),
    "fitness-not-a-table": ({"fitness": 5}, "fitness"),
    "settle-1e6": ({"settle_s": 1e6}, "settle_s"),
    "settle-negative": ({"settle_s": -1.0}, "settle_s"),
    "settle-nan": ({"settle_s": NAN}, "settle_s"),
    "settle-zero": ({"settle_s": 0.0}, "settle_s"),
    "settle-above-10": ({"settle_s": 10.01}, "settle_s"),
    "period-1e-12": ({"control_period_s": 1e-12}, "control_period_s"),
    "period-below-physics-step": ({"control_period_s": 0.9 * DT}, "control_period_s"),
    "period-zero": ({"control_period_s": 0.0}, "control_period_s"),
    "period-nan": ({"control_period_s": NAN}, "control_period_s"),
    "period-2": ({"control_period_s": 2.0}, "control_period_s"),
    "period-text": ({"control_period_s": "x"}, "control_period_s"),
    "width-negative": ({"width": -5, "render_mode": "rgb_array"}, "width"),
    "width-zero": ({"width": 0}, "width"),
    "width-huge": ({"width": 10**6, "render_mode": "rgb_array"}, "width"),
    "width-above-buffer": ({"width": 1281}, "width"),
    "width-nan": ({"width": NAN}, "width"),
    "width-fraction": ({"width": 64.5}, "width"),
    "height-negative": ({"height": -5, "render_mode": "rgb_array"}, "height"),
    "height-zero": ({"height": 0}, "height"),
    "height-huge": ({"height": 10**9}, "height"),
    "height-above-buffer": ({"height": 721}, "height"),
    "height-nan": ({"height": NAN}, "height"),
    "duration-nan": ({"duration_s": NAN}, "duration_s"),
    "duration-zero": ({"duration_s": 0.0}, "duration_s"),
    "duration-huge": ({"duration_s": 1e9}, "duration_s"),
    "duration-none": ({"duration_s": None}, "duration_s"),
    "scale-zero": ({"action_scale_rad": 0.0}, "action_scale_rad"),
    "scale-nan": ({"action_scale_rad": NAN}, "action_scale_rad"),
    "scale-negative": ({"action_scale_rad": -0.3}, "action_scale_rad"),
    "scale-above-pi": ({"action_scale_rad": 4.0}, "action_scale_rad"),
    "action-unknown": ({"action": "rad"}, "action"),
    "action-not-text": ({"action": 5}, "action"),
    "ranges-not-a-name": ({"ranges": 5}, "ranges"),
    "ranges-unknown": ({"ranges": "nope"}, "nope"),
    "render-mode": ({"render_mode": "rgb"}, "render_mode"),
    "robot": ({"robot": "bioloid-z"}, "bioloid-z"),
    "servo": ({"servo": "x"}, "servo"),
}


@pytest.mark.parametrize("entry", ENTRIES)
@pytest.mark.parametrize("case", list(BAD_OPTIONS))
def test_bad_option_is_one_input_error(case, entry):
    kw, word = BAD_OPTIONS[case]
    kw = {"duration_s": 0.1, **kw}
    start = time.perf_counter()
    with pytest.raises(InputError) as info:
        make(entry, **kw)
    assert word in one_line(info.value)
    assert time.perf_counter() - start < 5.0  # refused before anything is simulated


GOOD_OPTIONS = {
    # the valid neighbours of the bad values above: accepted, and the episode runs
    "mass-lightest": {"mass_kg": 0.1},
    "mass-heaviest-int": {"mass_kg": 10},
    "mass-numpy": {"mass_kg": np.float64(1.7)},
    "speed-0": {"moving_speed": 0},
    "speed-1023": {"moving_speed": 1023},
    "speed-numpy": {"moving_speed": np.int64(300)},
    "pose-list": {"init_pose": list(READY)},
    "pose-beyond-limits-clipped": {"init_pose": READY + 10.0},
    "fitness-dict": {"fitness": {"energy": 0.01, "distance": "euclidean"}},
    "fitness-config": {"fitness": FitnessConfig(abs=1.0)},
    "settle-one-physics-step": {"settle_s": DT},
    "period-one-physics-step": {"control_period_s": DT},
    "period-1.5-physics-steps": {"control_period_s": 1.5 * DT},
    "period-1": {"control_period_s": 1.0},
    "frame-1x1": {"width": 1, "height": 1},
    "frame-whole-buffer": {"width": 1280, "height": 720, "render_mode": "rgb_array"},
    "frame-numpy": {"width": np.int64(64), "height": np.int32(48)},
    "scale-small": {"action_scale_rad": 1e-3},
    "scale-pi": {"action_scale_rad": np.pi},
    "duration-one-tick": {"duration_s": 0.024},
}


@pytest.mark.parametrize("case", list(GOOD_OPTIONS))
def test_valid_neighbours_are_accepted(case):
    kw = {"duration_s": 0.1, **GOOD_OPTIONS[case]}
    env = gym.make(V1, **kw)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    for _ in range(3):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.isfinite(reward) and env.observation_space.contains(obs)
        if terminated or truncated:
            break
    env.close()


def test_longest_settle_resets_in_seconds():
    env = BioloidWalkEnv(settle_s=10.0, duration_s=0.1)
    start = time.perf_counter()
    env.reset(seed=0)
    assert time.perf_counter() - start < 30.0  # 4000 physics steps, not a hang
    assert env.settle_steps == 4000


BAD_ACTIONS = {
    # name: (action builder of J, a word the message names)
    "nan": (lambda a: np.where(np.arange(J) == 3, np.nan, a), "action[3]"),
    "inf": (lambda a: np.where(np.arange(J) == 0, np.inf, a), "action[0]"),
    "minus-inf": (lambda a: np.where(np.arange(J) == J - 1, -np.inf, a), f"action[{J - 1}]"),
    "all-nan": (lambda a: np.full(J, np.nan, np.float32), "action[0]"),
    "short": (lambda a: a[:-1], "shape"),
    "long": (lambda a: np.append(a, 0.0), "shape"),
    "batched": (lambda a: a[None], "shape"),
    "scalar": (lambda a: np.float32(0.0), "shape"),
    "text": (lambda a: ["a"] * J, "action"),
    "none": (lambda a: None, "action"),
}


@pytest.mark.parametrize("entry", ["class", "make-v1"])
@pytest.mark.parametrize("mode", ["offset", "normalised", "ticks"])
@pytest.mark.parametrize("case", list(BAD_ACTIONS))
def test_bad_action_is_one_input_error_and_simulates_nothing(case, mode, entry):
    build, word = BAD_ACTIONS[case]
    env = make(entry, action=mode, duration_s=0.2)
    env.reset(seed=0)
    good = env.action_space.sample()
    env.step(good)  # (gym.make's checker has seen its first step)
    inner = env.unwrapped
    j, tick = inner.j, inner.tick
    with pytest.raises(InputError) as info:
        env.step(build(good.copy()))
    assert word in one_line(info.value)
    assert (inner.j, inner.tick) == (j, tick)  # nothing sent, nothing simulated
    obs, *_ = env.step(good)  # the episode goes on
    assert inner.tick == tick + 1 and env.observation_space.contains(obs)


@pytest.mark.parametrize("mode", ["offset", "normalised", "ticks"])
def test_finite_actions_outside_the_space_are_clipped(mode):
    env = BioloidWalkEnv(action=mode, duration_s=0.1)
    env.reset(seed=0)
    high = env.action_space.high.astype(float)
    assert np.array_equal(env.goal_rad(high + 100.0), env.goal_rad(high))
    assert np.all(env.goal_rad(high + 100.0) <= env.hi_rad + 1e-12)
    env.step((high + 100.0).astype(np.float32))


def test_offset_action_is_the_reset_pose_plus_scale():
    env = BioloidWalkEnv(action="offset", action_scale_rad=0.2, duration_s=0.1)
    env.reset(seed=0)
    a = np.linspace(-1.0, 1.0, J)
    goal = env.goal_rad(a)
    assert np.allclose(goal, np.clip(READY + 0.2 * a, env.lo_rad, env.hi_rad))
    assert np.array_equal(env.goal_rad(np.zeros(J)), env.reset_pose)
    inside = np.abs(READY + 0.2 * a - goal) < 1e-12
    assert np.allclose(env.action_of(goal)[inside], a[inside])


@pytest.mark.parametrize("entry", ENTRIES)
def test_step_before_reset_raises_reset_needed(entry):
    env = make(entry, duration_s=0.1)
    with pytest.raises(gym.error.ResetNeeded) as info:
        env.step(env.action_space.sample())
    one_line(info.value)
    if entry == "class":
        assert isinstance(info.value, InputError)
        with pytest.raises(gym.error.ResetNeeded):
            env.episode_trajectory()


@pytest.mark.parametrize("entry", ENTRIES)
def test_step_after_truncation_raises_until_reset(entry):
    env = make(entry, duration_s=0.05)  # two ticks of 24 ms and the step at 50 ms
    env.reset(seed=0)
    zero = np.zeros(J, np.float32)
    ends = [env.step(zero)[3] for _ in range(3)]
    assert ends == [False, False, True]
    j = env.unwrapped.j
    with pytest.raises(gym.error.ResetNeeded) as info:
        env.step(zero)
    assert isinstance(info.value, InputError) and "truncated" in one_line(info.value)
    assert env.unwrapped.j == j  # no physics past the end
    env.reset()
    assert env.step(zero)[3] is False


@pytest.mark.parametrize("entry", ["class", "make-v0"])
def test_step_after_a_fall_raises_until_reset(entry):
    env = make(entry, action="normalised", duration_s=2.0)
    env.reset(seed=0)
    zero = np.zeros(J, np.float32)
    for _ in range(80):
        _, _, terminated, truncated, info = env.step(zero)
        if terminated or truncated:
            break
    assert terminated and info["fell"]
    with pytest.raises(gym.error.ResetNeeded) as info:
        env.step(zero)
    assert isinstance(info.value, InputError) and "terminated" in one_line(info.value)
    env.reset(seed=0)
    assert env.step(zero)[2] is False


BAD_RESET_OPTIONS = {
    "unknown-key": ({"seed": 1}, "seed"),
    "unknown-beside-known": ({"init_pose": READY, "ranges": "field"}, "ranges"),
    "pose-nan": ({"init_pose": np.where(np.arange(J) == 5, np.nan, READY)}, "init_pose']"),
    "pose-short": ({"init_pose": READY[:-1]}, "init_pose"),
    "pose-text": ({"init_pose": "ready"}, "init_pose"),
    "not-a-dict": (5, "options"),
    "list": ([("init_pose", READY)], "options"),
}


@pytest.mark.parametrize("entry", ENTRIES)
@pytest.mark.parametrize("case", list(BAD_RESET_OPTIONS))
def test_bad_reset_options_are_refused_and_change_nothing(case, entry):
    options, word = BAD_RESET_OPTIONS[case]
    env = make(entry, duration_s=0.2)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    inner = env.unwrapped
    j = inner.j
    with pytest.raises(InputError) as info:
        env.reset(seed=1, options=options)
    text = one_line(info.value)
    assert word in text
    if case.startswith("unknown"):
        assert "init_pose" in text  # lists what is accepted
    assert inner.j == j
    env.step(env.action_space.sample())  # the episode was left as it was


@pytest.mark.parametrize("entry", ENTRIES)
def test_reset_option_init_pose_is_honoured_for_one_episode(entry):
    env = make(entry, duration_s=0.1)
    inner = env.unwrapped
    bent = READY.copy()
    bent[0] += 0.3  # servo 1, a shoulder: the robot still stands
    obs_bent, _ = env.reset(seed=0, options={"init_pose": bent})
    assert np.allclose(inner.reset_pose, np.clip(bent, inner.lo_rad, inner.hi_rad))
    obs_ready, _ = env.reset(seed=0)  # no options: back to the constructor's pose
    assert np.array_equal(inner.reset_pose, inner.init_pose)
    assert obs_bent[0] != obs_ready[0] and np.array_equal(obs_bent[1:J], obs_ready[1:J])
    for options in ({}, {"init_pose": None}):
        env.reset(seed=0, options=options)
        assert np.array_equal(inner.reset_pose, inner.init_pose)


def test_v1_zero_action_stands_v0_zero_action_falls():
    zero = np.zeros(J, np.float32)
    v1 = gym.make(V1, duration_s=2.0)
    assert v1.unwrapped.action_kind == "offset"
    v1.reset(seed=0)
    heights = []
    while True:
        _, _, terminated, truncated, info = v1.step(zero)
        heights.append(info["p_pos"][2])
        if terminated or truncated:
            break
    assert truncated and not terminated and not info["fell"]
    assert min(heights) > 0.9 * pose.p_height_ready_m(v1.unwrapped.model)
    v0 = gym.make(V0, duration_s=2.0)
    assert v0.unwrapped.action_kind == "normalised"
    v0.reset(seed=0)
    for k in range(1, 84):  # noqa: B007 - k is the tick it fell at
        _, _, terminated, _, info = v0.step(zero)
        if terminated:
            break
    assert terminated and info["fell"] and k <= 30


def test_versions_keep_every_action_mode():
    for env_id in (V0, V1):
        for mode, high in (("offset", 1.0), ("normalised", 1.0), ("ticks", 1023.0)):
            env = gym.make(env_id, action=mode, duration_s=0.1)
            assert env.unwrapped.action_kind == mode
            assert env.action_space.shape == (J,) and env.action_space.high[0] == high


HEADLESS = textwrap.dedent(
    """
    import os, sys
    import gymnasium as gym
    import evogait.envs
    env = gym.make("evogait/BioloidWalk-v1", render_mode="rgb_array", duration_s=0.1,
                   width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    print(os.environ.get("MUJOCO_GL"), frame.shape, frame.dtype, int(frame.std() > 0))
    """
)


def test_render_works_headless_without_mujoco_gl():
    from evogait.viz import gl

    if gl.working_backend() is None:
        pytest.skip("neither EGL nor OSMesa renders on this machine")
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")
    }
    res = subprocess.run(
        [sys.executable, "-c", HEADLESS], env=env, capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr[-2000:]
    backend, *rest = res.stdout.split()
    assert backend in ("egl", "osmesa")
    assert " ".join(rest) == "(48, 64, 3) uint8 1"


def test_width_minus_five_does_not_reach_gl():
    """A frame of -5 pixels is refused at construction; the interpreter survives."""
    code = (
        "import evogait.envs\n"
        "from evogait.envs.walk import BioloidWalkEnv\n"
        "from evogait.errors import InputError\n"
        "try:\n"
        "    env = BioloidWalkEnv(render_mode='rgb_array', width=-5, duration_s=0.1)\n"
        "    env.reset(seed=0)\n"
        "    env.render()\n"
        "except InputError as exc:\n"
        "    print('refused:', exc)\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.startswith("refused: ") and "width" in res.stdout
