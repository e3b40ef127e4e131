"""Robots: specs, physical parameters, model builders, robot files, and their registry.

Holds ``RobotSpec`` (``spec``), ``RobotParams`` (``params``), the MJCF builders (``build``,
``actuators``, ``meshes`` and each robot's folder: ``bioloid_a``, ``bioloid_a_long``),
poses, summaries, robot files, and the registry (``registry``: ``ROBOTS``,
``get_robot``, ...), which this module fills with the robots of its folders and
exports. Code that needs the robot takes a spec (or a ``RobotParams``, whose ``name``
selects one) instead of importing module globals.

May import: the standard library, numpy, mujoco, pydantic, and of evogait only
``errors``, ``checks``, ``ax12``, ``section``, ``userfile`` and ``atomic`` (never
``units``, ``gait`` or anything above them: those import robots).
"""

from __future__ import annotations

from evogait.robot import bioloid_a, bioloid_a_long
from evogait.robot.registry import (
    DEFAULT_ROBOT,
    ROBOTS,
    UnknownRobotError,
    default_robot,
    get_robot,
    register,
    robot_of_model,
)
from evogait.robot.spec import RobotSpec

register(bioloid_a.SPEC)
register(bioloid_a_long.SPEC)

__all__ = [
    "DEFAULT_ROBOT",
    "ROBOTS",
    "RobotSpec",
    "UnknownRobotError",
    "default_robot",
    "get_robot",
    "robot_of_model",
]
