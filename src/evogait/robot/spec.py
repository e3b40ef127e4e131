"""RobotSpec: one frozen description of a robot's servos, names and model builder.

Everything evogait indexes "by servo" (gait targets, trajectories, actuators) follows
the spec's ``servo_ids`` order. Units conversion, gaits, the simulator and the model
summary read the robot from a spec instead of module globals, so a second robot is a
second spec in the ``evogait.robot.ROBOTS`` registry, not a fork. A spec builds its
model from a ``RobotParams`` (``build``, ``build_xml``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from evogait.robot.params import RobotParams

if TYPE_CHECKING:
    import mujoco

Axis = tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """A robot: servo IDs in actuator order, joint names and axes, ticks, names, builder.

    Specs are singletons in ``ROBOTS`` and compare by identity. All per-servo tuples
    have one entry per servo, in ``servo_ids`` order (the actuator order of the model).

    Example:
      >>> from evogait.robot import get_robot
      >>> spec = get_robot("bioloid-a")
      >>> spec.num_servos, spec.servo_ids[:3], spec.joint_names[6]
      (18, (1, 2, 3), 'r_hip_yaw')
      >>> spec.index([7, 9]).tolist()  # positions of IDs 7 and 9 in actuator order
      [6, 8]
    """

    name: str
    """Registry key and ``--robot`` choice, e.g. "bioloid-a"."""
    title: str
    """Human-readable name for summaries."""
    model_name: str
    """MJCF ``<mujoco model=...>`` name; unique per spec, it maps a compiled model back."""
    servo_ids: tuple[int, ...]
    """Bus IDs of the servos in actuator order."""
    joint_names: tuple[str, ...]
    """Joint (and actuator) name of each servo."""
    joint_axes: tuple[Axis, ...]
    """Body-frame axis about which a rising tick value turns the child link."""
    zero_ticks: tuple[float, ...]
    """Tick value of each servo in the reference pose (joint angle 0)."""
    tick_limits: tuple[tuple[int, int], ...]
    """Lowest and highest commandable tick of each servo."""
    ready_pose_ticks: tuple[int, ...]
    """Pose a gait's undriven servos take when not held, ticks."""
    gait_ids: tuple[int, ...]
    """Servos a gait drives unless told otherwise."""
    physical_mass_kg: float
    """Total mass of the real robot; ``RobotParams.mass_kg`` scales relative to it."""
    mass_presets_kg: Mapping[str, float]
    """Named total masses (``--preset``)."""
    build_xml_fn: Callable[[RobotParams], str] = field(repr=False)
    """Model builder: RobotParams -> MJCF text using the names below."""
    torso_body: str = "torso"
    """Root body (carries the free joint)."""
    foot_bodies: tuple[str, ...] = ("r_foot", "l_foot")
    """Foot bodies, (right, left)."""
    foot_geoms: tuple[str, ...] = ("r_sole", "l_sole")
    """Sole geoms touching the floor, (right, left)."""
    floor_geom: str = "floor"
    """The floor plane."""
    tracked_site: str = "p"
    """Tracked torso point (the thesis' P, fig. 4.2)."""
    sole_sites: tuple[str, ...] = ("r_sole_centre", "l_sole_centre")
    """Sole-centre sites, also the names of their position sensors, (right, left)."""
    top_geom: str = "head"
    """Highest geom when standing straight (standing height)."""
    tracked_pos_sensor: str = "p_pos"
    """framepos sensor of the tracked site."""
    torso_quat_sensor: str = "torso_quat"
    """framequat sensor of the torso body."""
    foot_contact_sensors: tuple[str, ...] = ("r_foot_contact", "l_foot_contact")
    """Per-foot floor contact sensors (found, force, pos), (right, left)."""
    ground_contact_sensor: str = "ground_contact"
    """Contact sensor of the floor with the whole robot."""

    def __post_init__(self) -> None:
        n = len(self.servo_ids)
        if n == 0 or len(set(self.servo_ids)) != n:
            raise ValueError(f"robot {self.name}: servo_ids must be non-empty and unique")
        for what in ("joint_names", "joint_axes", "zero_ticks", "tick_limits", "ready_pose_ticks"):
            if len(getattr(self, what)) != n:
                raise ValueError(f"robot {self.name}: {what} needs {n} entries")
        if not set(self.gait_ids) <= set(self.servo_ids):
            raise ValueError(f"robot {self.name}: gait_ids are not all servo IDs")
        object.__setattr__(self, "mass_presets_kg", MappingProxyType(dict(self.mass_presets_kg)))

    # ------------------------------------------------------------------ servos
    @property
    def num_servos(self) -> int:
        """Number of servos (actuators)."""
        return len(self.servo_ids)

    @functools.cached_property
    def _position(self) -> dict[int, int]:
        return {sid: i for i, sid in enumerate(self.servo_ids)}

    @functools.cached_property
    def zero_ticks_array(self) -> np.ndarray:
        """``zero_ticks`` as a read-only float array in actuator order."""
        out = np.array(self.zero_ticks, dtype=float)
        out.flags.writeable = False
        return out

    @functools.cached_property
    def tick_limits_array(self) -> np.ndarray:
        """(num_servos, 2) read-only float array of ``tick_limits``."""
        out = np.array(self.tick_limits, dtype=float).reshape(self.num_servos, 2)
        out.flags.writeable = False
        return out

    def index(self, ids: Iterable[int] | np.ndarray) -> np.ndarray:
        """Positions of the given servo IDs in actuator order.

        Args:
          ids: servo IDs of this robot.

        Returns:
          (len(ids),) int array. Raises ValueError for an ID the robot does not have.
        """
        try:
            return np.array([self._position[int(i)] for i in np.ravel(ids)], dtype=int)
        except KeyError as error:
            raise ValueError(
                f"servo ID {error.args[0]} is outside {self.id_text} (robot {self.name})"
            ) from None

    @property
    def id_text(self) -> str:
        """The servo IDs for messages: "1..18" when contiguous, else a list."""
        ids = sorted(self.servo_ids)
        if ids == list(range(ids[0], ids[-1] + 1)):
            return f"{ids[0]}..{ids[-1]}"
        return ", ".join(map(str, ids))

    def has_servo(self, servo_id: int) -> bool:
        """Whether ``servo_id`` is one of the robot's servo IDs."""
        return servo_id in self._position

    def shares_servos(self, other: RobotSpec) -> bool:
        """Whether ``other`` has the same servo IDs, names, zeros and limits in the same
        order, so joint targets of one drive the other unchanged."""
        return other is self or (
            self.servo_ids == other.servo_ids
            and self.joint_names == other.joint_names
            and self.zero_ticks == other.zero_ticks
            and self.tick_limits == other.tick_limits
        )

    def joint_sensors(self, kind: str) -> tuple[str, ...]:
        """Names of the per-servo sensors of one kind ("pos", "vel" or "frc"), in order."""
        if kind not in ("pos", "vel", "frc"):
            raise ValueError(f"unknown joint sensor kind {kind!r}; expected pos, vel or frc")
        return tuple(f"{name}_{kind}" for name in self.joint_names)

    def variant(self, **changes: object) -> RobotSpec:
        """A new spec with some fields replaced (a variant sharing the rest)."""
        return replace(self, **changes)

    # ------------------------------------------------------------------- model
    def build_xml(self, params: RobotParams | None = None) -> str:
        """MJCF text of this robot (``params.name`` is taken to be this robot)."""
        return self.build_xml_fn(self._own(params))

    def build(self, params: RobotParams | None = None) -> mujoco.MjModel:
        """Compiled model of this robot (cached per parameter set; read-only)."""
        from evogait.robot.build import build_model  # imports mujoco: only when building

        return build_model(self._own(params))

    def _own(self, params: RobotParams | None) -> RobotParams:
        if params is None:
            return RobotParams(name=self.name)
        return params if params.name == self.name else replace(params, name=self.name)
