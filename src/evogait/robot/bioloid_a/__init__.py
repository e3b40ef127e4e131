"""The Robotis Bioloid Premium Type A humanoid: 18 AX-12A servos (the default robot).

Holds its ``SPEC`` (this module), its constants (IDs, names, axes, zero ticks, ready
pose), its geometry and link masses (``params``) and its MJCF builder (``build``).
May import: numpy and, of evogait, ``ax12`` and the robot package's ``spec``,
``params`` (as a type) and ``actuators``; never the registry's users (``units``,
``gait``), nor the registry, which ``evogait.robot`` fills with ``SPEC``.
"""

from __future__ import annotations

from evogait.robot.bioloid_a import constants as C
from evogait.robot.bioloid_a.build import build_xml
from evogait.robot.bioloid_a.params import PHYSICAL_MASS_KG, PRESETS_KG
from evogait.robot.spec import RobotSpec

SPEC = RobotSpec(
    name="bioloid-a",
    title="Robotis Bioloid Premium, Type A",
    model_name="bioloid_type_a",
    servo_ids=C.SERVO_IDS,
    joint_names=C.JOINT_NAMES,
    joint_axes=tuple(C.JOINT_AXES[i] for i in C.SERVO_IDS),
    zero_ticks=C.ZERO_TICKS,
    tick_limits=C.TICK_LIMITS,
    ready_pose_ticks=C.READY_POSE_TICKS,
    gait_ids=C.GAIT_IDS,
    physical_mass_kg=PHYSICAL_MASS_KG,
    mass_presets_kg=PRESETS_KG,
    build_xml_fn=build_xml,
    torso_body=C.TORSO_BODY,
    foot_bodies=C.FOOT_BODIES,
    foot_geoms=C.FOOT_GEOMS,
    floor_geom=C.FLOOR_GEOM,
    tracked_site=C.P_SITE,
    sole_sites=C.SOLE_SITES,
    top_geom=C.HEAD_GEOM,
)

__all__ = ["SPEC"]
