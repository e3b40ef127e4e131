"""Gymnasium environments of the simulated Bioloid (``import evogait.envs`` registers them).

``ENVS`` lists them as ``{id: "module:Class"}`` and ``ENV_KWARGS`` the defaults each
version sets; importing this package registers each with ``gymnasium.register``, so
``gymnasium.make("evogait/BioloidWalk-v1")`` works after ``import evogait.envs`` (the
project declares no Gymnasium entry point).

- ``evogait/BioloidWalk-v1``: actions are offsets about the reset pose (``action='offset'``,
  0.3 rad at +-1): a zero action stands.
- ``evogait/BioloidWalk-v0``: actions span each servo's tick range (``'normalised'``): a
  zero action sends every servo to its centre tick, and the robot falls within a second.

Importing this package also picks the headless OpenGL backend as ``evogait video`` does
(``viz.gl.select_backend``: without a display and without ``MUJOCO_GL`` it sets
``MUJOCO_GL`` to the first of EGL, OSMesa that renders), before the environment imports
MuJoCo, so that ``render()`` works on a machine without a display.

The environment is ``walk.BioloidWalkEnv``; ``options`` checks its arguments as the
command line does, ``actions`` says what an action means, ``observation`` what the policy
reads, ``chain`` feeds the actions through the servo goal chain.

May import: ``sim`` (through its public names: ``sim.sensors``, ``sim.rollout``),
``robot``, ``robust``, ``fitness``, ``metrics``, ``evolve``'s config validation and
``SimulateOptions``, ``cli.common.Number`` and ``viz.gl``; nothing imports ``envs``
but the entry points below.

Example:
  >>> import gymnasium as gym
  >>> import evogait.envs
  >>> env = gym.make("evogait/BioloidWalk-v1", duration_s=1.0)
  >>> obs, info = env.reset(seed=0)
  >>> obs.shape
  (44,)
"""

from __future__ import annotations

from evogait.viz import gl as _gl

# MuJoCo reads MUJOCO_GL once, when it is first imported (walk.py imports it): choose now.
_gl.select_backend()

import gymnasium as gym  # noqa: E402 - after the backend is chosen

ENVS = {
    "evogait/BioloidWalk-v0": "evogait.envs.walk:BioloidWalkEnv",
    "evogait/BioloidWalk-v1": "evogait.envs.walk:BioloidWalkEnv",
}
"""Environment id -> entry point."""
ENV_KWARGS = {
    "evogait/BioloidWalk-v0": {"action": "normalised"},
    "evogait/BioloidWalk-v1": {"action": "offset"},
}
"""Environment id -> the keyword defaults of that version (``gym.make``'s own win)."""

for _id, _entry in ENVS.items():
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry, max_episode_steps=None, kwargs=ENV_KWARGS[_id])

__all__ = ["ENVS", "ENV_KWARGS"]
