"""Train Stable-Baselines3 PPO on evogait/BioloidWalk-v1 for a few thousand steps.

Needs the ``rl`` extra (``pip install 'evogait[rl]'``: stable-baselines3 and torch).

    python examples/train_ppo.py --timesteps 4096 --out ppo_bioloid.zip

``--env evogait/BioloidWalk-v0`` trains on the normalised actions of v0 instead (v1's
offsets about the standing pose: a zero action stands).

Prints the wall time, the mean return of the training episodes and one deterministic
evaluation episode (its return, dx and whether it fell). A few thousand steps only
show that the pieces fit: a walking policy needs millions (see docs/gymnasium.md).
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import evogait.envs  # noqa: F401 - registers evogait/BioloidWalk-v0 and -v1

ENV_ID = "evogait/BioloidWalk-v1"


def train(
    timesteps: int = 4096,
    seed: int = 0,
    duration_s: float = 5.0,
    ranges: str | None = None,
    n_steps: int = 512,
    out: str | None = None,
    env_id: str = ENV_ID,
) -> dict:
    """Train PPO; return {'wall_s', 'timesteps', 'train_episodes', 'train_return_mean',
    'eval_return', 'eval_dx_m', 'eval_fell'}."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make(env_id, duration_s=duration_s, ranges=ranges))
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=n_steps,
        batch_size=min(64, n_steps),
        n_epochs=4,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall_s = time.perf_counter() - start
    returns = env.get_episode_rewards()
    if out:
        model.save(out)
    obs, _ = env.reset(seed=seed + 1)
    total, done = 0.0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        done = terminated or truncated
    metrics = env.unwrapped.episode_metrics()
    env.close()
    return {
        "wall_s": round(wall_s, 2),
        "timesteps": int(model.num_timesteps),
        "train_episodes": len(returns),
        "train_return_mean": float(np.mean(returns)) if returns else None,
        "eval_return": total,
        "eval_dx_m": metrics["dx_m"],
        "eval_fell": metrics["fell"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=4096, help="environment steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=5.0, help="episode time limit, s")
    parser.add_argument("--ranges", default=None, help="randomise: default, field or a file")
    parser.add_argument("--n-steps", type=int, default=512, help="PPO rollout length")
    parser.add_argument("--out", default=None, help="save the policy here (.zip)")
    parser.add_argument("--env", default=ENV_ID, help="environment id (default: %(default)s)")
    args = parser.parse_args()
    result = train(
        args.timesteps, args.seed, args.duration, args.ranges, args.n_steps, args.out, args.env
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
