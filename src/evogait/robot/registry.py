"""Robots: the ``ROBOTS`` registry of robot specs and the lookups around it.

``ROBOTS`` maps each ``--robot`` name to its frozen ``RobotSpec``; the Bioloid Premium
Type A (``bioloid-a``) is the default. Code that needs the robot takes a spec (or a
``RobotParams``, whose ``name`` selects one) instead of importing module globals.

Example:
  >>> from evogait.robot import ROBOTS, get_robot
  >>> list(ROBOTS)
  ['bioloid-a', 'bioloid-a-long']
  >>> try:
  ...     get_robot("bioloid-b")
  ... except UnknownRobotError as error:
  ...     print(error)
  unknown robot 'bioloid-b'; choose one of: bioloid-a, bioloid-a-long
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from evogait.robot import bioloid_a, bioloid_a_long
from evogait.robot.spec import RobotSpec, UnknownRobotError

if TYPE_CHECKING:
    import mujoco

DEFAULT_ROBOT = "bioloid-a"
"""Name of the robot used when none is given."""

ROBOTS: dict[str, RobotSpec] = {spec.name: spec for spec in (bioloid_a.SPEC, bioloid_a_long.SPEC)}

_BY_MODEL_NAME = {spec.model_name: spec for spec in ROBOTS.values()}


def get_robot(name: Any) -> RobotSpec:
    """The registered spec called ``name``; UnknownRobotError (one line) names the choices."""
    spec = ROBOTS.get(name) if isinstance(name, str) else None
    if spec is None:
        shown = repr(name) if len(repr(name)) <= 40 else repr(name)[:37] + "..."
        raise UnknownRobotError(f"unknown robot {shown}; choose one of: {', '.join(ROBOTS)}")
    return spec


def default_robot() -> RobotSpec:
    """The spec of ``DEFAULT_ROBOT`` (the Bioloid Premium Type A)."""
    return ROBOTS[DEFAULT_ROBOT]


def robot_of_model(model: mujoco.MjModel) -> RobotSpec:
    """The registered spec a compiled model was built from (by its MJCF model name)."""
    name = bytes(model.names[: model.name_bodyadr[0]]).split(b"\0", 1)[0].decode()
    spec = _BY_MODEL_NAME.get(name)
    if spec is None:
        raise UnknownRobotError(f"model {name!r} is not a registered robot ({', '.join(ROBOTS)})")
    return spec


__all__ = [
    "DEFAULT_ROBOT",
    "ROBOTS",
    "RobotSpec",
    "UnknownRobotError",
    "default_robot",
    "get_robot",
    "robot_of_model",
]
