"""The robot registry: ``ROBOTS`` by ``--robot`` name, the default robot and lookups.

``ROBOTS`` maps each name to its frozen ``RobotSpec``; the Bioloid Premium Type A
(``bioloid-a``) is the default. The registry sits below every robot: a spec's builder,
``RobotParams`` (whose ``name`` selects a spec) and the units conversions look robots up
here, and the package ``evogait.robot`` fills it with its robots (``register``) when it
is first imported, which Python does before any of its modules, this one included. So
nothing that imports a robot is imported here.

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

from evogait.errors import InputError

if TYPE_CHECKING:
    import mujoco

    from evogait.robot.spec import RobotSpec

DEFAULT_ROBOT = "bioloid-a"
"""Name of the robot used when none is given."""

ROBOTS: dict[str, RobotSpec] = {}
"""Every registered robot by name, in registration order (``evogait.robot`` fills it)."""


class UnknownRobotError(InputError, ValueError):
    """A robot name that is not in the registry (one line naming the choices)."""


def register(spec: RobotSpec) -> RobotSpec:
    """Add a robot to ``ROBOTS``.

    Args:
      spec: the robot; its ``name`` and ``model_name`` must be new.

    Returns:
      ``spec``. Raises ValueError for a name or model name already registered.
    """
    if spec.name in ROBOTS or any(s.model_name == spec.model_name for s in ROBOTS.values()):
        raise ValueError(f"robot {spec.name!r} (model {spec.model_name!r}) is registered")
    ROBOTS[spec.name] = spec
    return spec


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
    spec = next((s for s in ROBOTS.values() if s.model_name == name), None)
    if spec is None:
        raise UnknownRobotError(f"model {name!r} is not a registered robot ({', '.join(ROBOTS)})")
    return spec


__all__ = [
    "DEFAULT_ROBOT",
    "ROBOTS",
    "UnknownRobotError",
    "default_robot",
    "get_robot",
    "register",
    "robot_of_model",
]
