"""evogait/BioloidWalk-v0 and -v1: Gymnasium's checks, the vector API, seeding, and the
same rollout as ``Simulator.run`` / ``evogait simulate`` for a gait played as a policy."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import evogait.envs  # noqa: F401 - registers the environment
from evogait.envs.walk import BioloidWalkEnv
from evogait.errors import InputError
from evogait.fitness import FitnessConfig
from evogait.gait import load_gait
from evogait.robust.config import RandomiseConfig
from evogait.score import score_batch
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.sim.servo import control_period

ENV_ID = "evogait/BioloidWalk-v1"
V0 = "evogait/BioloidWalk-v0"


def play(env: BioloidWalkEnv, gait, seed: int = 0) -> tuple[float, int]:
    """Reset, then send the gait's goal of every tick k (gait time k T) until the episode
    ends; returns (return, steps)."""
    env.reset(seed=seed)
    step_s = env.control_step_s
    total, k = 0.0, 0
    while True:
        goal = gait.joint_targets(np.array([np.float64(k) * step_s]))[0]
        _, reward, terminated, truncated, _ = env.step(env.action_of(goal))
        total, k = total + reward, k + 1
        if terminated or truncated:
            return total, k


def gait_env(gait, duration_s: float, **kw) -> BioloidWalkEnv:
    """The environment that plays ``gait`` as ``Simulator.run`` does: the gait's own
    control step and its first pose as the reset pose."""
    return BioloidWalkEnv(
        duration_s=duration_s,
        control_period_s=control_period(gait.period_s, 0.024),
        init_pose=gait.joint_targets(np.zeros(1))[0],
        **kw,
    )


@pytest.mark.filterwarnings("ignore:.*out of date:DeprecationWarning")
@pytest.mark.parametrize("env_id", [V0, ENV_ID])
def test_check_env_passes(env_id):
    env = gym.make(env_id, duration_s=0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env warns about what it dislikes
        check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (44,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    assert env.action_space.shape == (18,)


def test_vector_api_sync():
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", duration_s=0.1)
    obs, _ = envs.reset(seed=3)
    assert obs.shape == (2, 44)
    done = np.zeros(2, dtype=bool)
    for _ in range(6):  # 0.1 s is 5 ticks of 24 ms: truncates, then autoresets
        obs, reward, terminated, truncated, _ = envs.step(np.zeros((2, 18), np.float32))
        assert obs.shape == (2, 44) and reward.shape == (2,) and np.isfinite(reward).all()
        done |= truncated
    assert done.all() and not terminated.any()
    envs.close()


def test_same_seed_same_episode_other_seed_another_variant():
    def episode(seed: int) -> tuple[np.ndarray, list[float], float]:
        env = BioloidWalkEnv(ranges="default", duration_s=0.3)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        rewards = [env.step(env.action_space.sample())[1] for _ in range(5)]
        return obs, rewards, env.params.mass_kg

    a, b, c = episode(7), episode(7), episode(8)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
    assert a[2] != c[2]


def test_ranges_draw_a_new_variant_per_reset():
    env = BioloidWalkEnv(ranges="field", duration_s=0.1)
    env.reset(seed=1)
    first = env.params
    env.reset()  # no seed: the next draw of the same generator
    second = env.params
    env.reset(seed=1)
    assert env.params == first != second
    nominal = BioloidWalkEnv(duration_s=0.1)
    nominal.reset(seed=1)
    assert nominal.params == nominal.base  # ranges=None: the robot as given


CASES = {
    # name: (gait, simulated s, environment options)
    "fast": ("fast", 2 * 0.6655295975465192, {}),
    "original": ("original", 2.0, {}),
    # per-servo latencies, goal noise and start-pose noise of the field ranges
    "fast-field": ("fast", 1.5, {"ranges": "field"}),
    # a floor pitched 0.18 rad nose down: the fast gait falls at 1.82 s
    "fast-falls": ("fast", 2.5, {"ranges": RandomiseConfig(floor_pitch_rad=(-0.18, -0.18))}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_gait_as_policy_is_bit_identical_to_simulate(case):
    name, duration_s, kw = CASES[case]
    gait = load_gait(name)
    weights = FitnessConfig(energy=0.01, abs=1.0)
    env = gait_env(gait, duration_s, fitness=weights, **kw)
    ret, _ = play(env, gait)
    scenario = Scenario(robot=env.params, duration_s=duration_s)  # the variant played
    with Simulator(1) as sim:
        (scored,) = score_batch(sim.run([gait], scenario), [gait], scenario, weights)
    sim_m, env_m = scored.metrics, env.episode_metrics()
    for key in ("dx_m", "dy_m", "fell", "time_to_fall_s", "abs_m", "energy_j"):
        assert env_m[key] == sim_m[key], key  # bit for bit
    p_env = env.episode_trajectory().p_pos  # (the simulator runs on to its chunk's end)
    assert np.array_equal(p_env, scored.traj.p_pos[: len(p_env)])
    # The return telescopes to the [fitness] score (no ZMP, heading or continuity weight).
    assert ret == pytest.approx(sim_m["fitness"], abs=1e-12)
    assert sim_m["fell"] == (case == "fast-falls")


def test_episode_ends_at_the_time_limit():
    env = BioloidWalkEnv(duration_s=0.24)  # ten ticks of 24 ms
    env.reset(seed=0)
    zero = np.zeros(18, np.float32)
    ends = [env.step(zero)[3] for _ in range(11)]
    assert ends == [False] * 10 + [True]  # the 11th tick plays the last sample at 0.24 s
    assert env.episode_trajectory().time_s[-1] == pytest.approx(0.24)


def test_observation_is_the_servo_registers():
    env = BioloidWalkEnv(duration_s=0.3)
    obs, _ = env.reset(seed=0)
    ready = np.array(env.spec_robot.ready_pose_ticks, dtype=np.float32)
    # Standing in the ready pose after the settle: within a few ticks of it, whole ticks.
    assert np.all(np.abs(obs[:18] - ready) <= 12) and np.all(obs[:18] == np.round(obs[:18]))
    assert np.all(np.abs(obs[18:36]) <= 30)  # nearly still, 0.111 rpm units
    assert np.linalg.norm(obs[36:40]) == pytest.approx(1.0, abs=1e-6)
    assert np.all(np.abs(obs[40:42] - 250) <= 25)  # the gyro's rest, ADC counts
    assert obs[42:44].tolist() == [1.0, 1.0]  # both feet down


def test_ticks_actions_and_robot_files(tmp_path):
    env = BioloidWalkEnv(action="ticks", duration_s=0.1)
    assert env.action_space.low[0] == 0 and env.action_space.high[0] == 1023
    goal = env.goal_rad(np.array(env.spec_robot.ready_pose_ticks, dtype=float))
    assert np.allclose(goal, env.init_pose)
    path = tmp_path / "robot.toml"
    path.write_text('robot = "bioloid-a"\n[servo]\nlatency_s = 0.05\n')
    env = BioloidWalkEnv(robot=str(path), duration_s=0.1)
    assert env.base.servo.latency_s == 0.05
    with pytest.raises(InputError, match="neither a robot"):
        BioloidWalkEnv(robot="bioloid-z")
    with pytest.raises(InputError, match="unknown action"):
        BioloidWalkEnv(action="rad")
    with pytest.raises(InputError, match="duration_s"):
        BioloidWalkEnv(duration_s=0.0)
    with pytest.raises(InputError, match="settle_s"):
        BioloidWalkEnv(settle_s=0.0)


def test_rgb_array_frame():
    from evogait.viz import gl

    env = gym.make(ENV_ID, render_mode="rgb_array", duration_s=0.1, width=64, height=48)
    env.reset(seed=0)
    try:
        frame = env.render()
    except gl.RenderError as exc:
        pytest.skip(str(exc))
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.std() > 0  # not a blank image
    check_env(env.unwrapped)  # its render check too
    env.close()
