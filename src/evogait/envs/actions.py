"""What an action means: the three action units of ``BioloidWalkEnv`` and their goals.

An action is (J,) numbers, one per servo in the robot's servo order. ``ActionUnits``
turns one into the goals in rad the chain sends (``goal_rad``), the goals back into the
action that sends them (``action_of``), and gives the action space of its unit.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from evogait import units
from evogait.envs.options import angles
from evogait.robot.spec import RobotSpec

ACTIONS = ("offset", "normalised", "ticks")
"""Action units: 'offset' [-1, 1] times ``action_scale_rad`` about the reset pose (a zero
action stands; the default of ``BioloidWalk-v1``), 'normalised' [-1, 1] over each servo's
tick range (0 is the centre tick; the default of ``BioloidWalk-v0`` and of the class), or
'ticks', the goal-position register (0..1023 on the Type A; rounded by the chain)."""
DEFAULT_ACTION_SCALE_RAD = 0.3
"""Offset of a full action (+-1) in rad (17 deg), as MuJoCo Playground's OP3 tasks."""
MAX_ACTION_SCALE_RAD = math.pi
"""Largest ``action_scale_rad``: half a turn (the AX-12's 300 deg span is 5.2 rad)."""


class ActionUnits:
    """One of ``ACTIONS`` on a robot: actions to goals and back, and the action space.

    Args:
      kind: 'offset', 'normalised' or 'ticks' (checked by the caller).
      scale_rad: the offset of a full 'offset' action in rad.
      robot: the robot spec (its servos' tick limits and ranges).
    """

    def __init__(self, kind: str, scale_rad: float, robot: RobotSpec):
        self.kind = kind
        self.scale_rad = scale_rad
        self.robot = robot
        self.lo_rad, self.hi_rad = units.servo_range_rad(robot=robot)
        self.lo_ticks, self.hi_ticks = units.tick_limits(robot=robot)

    def space(self) -> gym.spaces.Box:
        """The (J,) float32 action space: the tick limits for 'ticks', else [-1, 1]."""
        j = self.robot.num_servos
        if self.kind == "ticks":
            return gym.spaces.Box(
                self.lo_ticks.astype(np.float32), self.hi_ticks.astype(np.float32), (j,), np.float32
            )
        return gym.spaces.Box(-1.0, 1.0, (j,), np.float32)

    def goal_rad(self, action: np.ndarray, reset_pose: np.ndarray) -> np.ndarray:
        """(J,) goals in rad of an action (clipped to the action space, then, for 'offset',
        to the servos' limits).

        Args:
          action: J numbers in this unit.
          reset_pose: the episode's reset pose in rad (what 'offset' is relative to).

        Returns:
          The goals.

        Raises:
          InputError: the action is not J numbers, or one is NaN or infinite (MuJoCo would
            otherwise zero the controls silently).
        """
        a = angles(action, self.robot.num_servos, "action")
        if self.kind == "offset":
            goal = reset_pose + self.scale_rad * np.clip(a, -1.0, 1.0)
            return np.clip(goal, self.lo_rad, self.hi_rad)
        if self.kind == "normalised":
            a = np.clip(a, -1.0, 1.0)
            return self.lo_rad + (a + 1.0) * 0.5 * (self.hi_rad - self.lo_rad)
        ticks = np.clip(a, self.lo_ticks, self.hi_ticks)
        return units.ticks_to_rad(ticks, robot=self.robot)

    def action_of(self, goal_rad: np.ndarray, reset_pose: np.ndarray) -> np.ndarray:
        """The action (float64) that sends ``goal_rad`` (inverse of ``goal_rad``).

        Args:
          goal_rad: (J,) goals in rad.
          reset_pose: the episode's reset pose in rad; an 'offset' action is relative to
            it and may lie outside [-1, 1] for a goal farther than ``scale_rad``.

        Returns:
          The action.
        """
        g = np.asarray(goal_rad, dtype=float)
        if self.kind == "offset":
            return (g - reset_pose) / self.scale_rad
        if self.kind == "normalised":
            return 2.0 * (g - self.lo_rad) / (self.hi_rad - self.lo_rad) - 1.0
        return units.rad_to_ticks(g, robot=self.robot)
