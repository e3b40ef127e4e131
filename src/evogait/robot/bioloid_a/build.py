"""Build the Bioloid Premium Type A MJCF from named parameters (fact sheet sections 1-3).

One ``create_<part>()`` per limb returns MJCF text; ``build_xml`` assembles the model
(``evogait.robot.build.build_model`` compiles it). Names, IDs, axes and ranges come from
the robot's spec; segment lengths and masses from a ``LegBuild``. Frames: x forward,
y left, z up. The torso frame origin sits midway between the shoulder-pitch axes; the
reference pose (all joint angles 0) has the legs straight and the arms straight out
sideways (T-pose). Each hinge turns about the fact sheet's axis for a rising AX-12
value, so joint angle = (ticks - zero) * rad/tick.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from evogait import ax12
from evogait.robot.actuators import create_actuators
from evogait.robot.bioloid_a.constants import GYRO_SENSOR, GYRO_SITE
from evogait.robot.bioloid_a.params import (
    ARM_LINK_MASSES,
    THIGH_LENGTH_M,
    TORSO_MASS_KG,
    TYPE_A,
    LegBuild,
)

if TYPE_CHECKING:
    from evogait.robot.params import RobotParams
    from evogait.robot.spec import RobotSpec

# Type A leg segment lengths the link boxes below are drawn for; other builds stretch them.
_SHIN_LENGTH_M = 0.071

STAND_HEIGHT_M = 0.5
"""Height of the torso frame on the stand (``RobotParams.on_stand``): the soles hang
~0.2 m clear of the floor in any pose."""

BACKLASH_SUFFIX = "_backlash"
"""Name suffix of a servo's free-play hinge (only in models with backlash)."""
BACKLASH_ARMATURE = 1e-4
"""A free-play hinge's own inertia, 2 % of the gear's: it keeps the joint regular."""
# Its stops: a stiff, nearly hard limit (MuJoCo's default limit lets a loaded ankle
# sink 50x past a 2.5 mrad stop; this one, 15 %, measured on the standing robot).

# Collision groups: bit 0 floor, bit 1 right leg, bit 2 left leg, bit 3 torso and arms.
# The legs collide with the floor and with each other; torso and arms only with the floor.
_FLOOR = (1, 15)
_RIGHT_LEG = (2, 1 | 4)
_LEFT_LEG = (4, 1 | 2)
_UPPER = (8, 1)

_SERVO_RGBA = "0.15 0.15 0.17 1"
_FRAME_RGBA = "0.78 0.80 0.84 1"
_SOLE_RGBA = "0.25 0.45 0.85 1"


def _v(*x: float) -> str:
    return " ".join(f"{float(a):.10g}" for a in x)


def _box_inertia(mass: float, size: tuple[float, float, float]) -> str:
    """Diagonal inertia (kg m^2) of a solid box of full side lengths ``size``."""
    x, y, z = size
    return _v(mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def _inertial(
    mass: float, pos: tuple[float, float, float], size: tuple[float, float, float]
) -> str:
    return (
        f'<inertial pos="{_v(*pos)}" mass="{mass:.10g}" diaginertia="{_box_inertia(mass, size)}"/>'
    )


def _box(name: str, pos, size, rgba: str, group: tuple[int, int], extra: str = "") -> str:
    half = [s / 2 for s in size]
    return (
        f'<geom name="{name}" type="box" pos="{_v(*pos)}" size="{_v(*half)}" rgba="{rgba}" '
        f'contype="{group[0]}" conaffinity="{group[1]}"{extra}/>'
    )


def _joint(p: RobotParams, servo_id: int) -> str:
    """The servo's hinge; with backlash, a second hinge on the same axis after it: the
    link's free play of +-backlash/2 around the gear (``ServoParams.backlash_rad``)."""
    spec, backlash_rad = p.spec, p.servo.backlash_rad
    (i,) = spec.index([servo_id])
    name = spec.joint_names[i]
    lo, hi = ax12.servo_range_rad(np.array([servo_id]), spec)
    axis = _v(*spec.joint_axes[i])
    out = f'<joint name="{name}" axis="{axis}" range="{lo[0]:.10g} {hi[0]:.10g}"/>'
    if backlash_rad > 0:
        half = backlash_rad / 2
        out += (
            f'<joint name="{name}{BACKLASH_SUFFIX}" axis="{axis}" range="{-half:.10g} '
            f'{half:.10g}" damping="0" armature="{BACKLASH_ARMATURE:.10g}" frictionloss="0" '
            f'solreflimit="{2 * p.sim_dt:.10g} 1" solimplimit="0.99 0.999 0.001"/>'
        )
    return out


def create_torso(p: RobotParams) -> str:
    """Torso geoms, inertia, the tracked point P (thesis fig. 4.2) at the frame origin and
    the gyro's site."""
    spec = p.spec
    m = TORSO_MASS_KG * p.mass_scale
    # Battery and CM-530 sit low in the torso; 4 servos at shoulder and hip level.
    com = np.add((-0.005, 0.0, -0.025), p.torso_com_offset_m)
    return "\n".join(
        [
            _inertial(m, com, (0.08, 0.10, 0.12)),
            _box("torso_upper", (0, 0, -0.005), (0.08, 0.103, 0.0635), _FRAME_RGBA, _UPPER),
            _box("torso_lower", (0, 0, -0.055), (0.065, 0.099, 0.043), _SERVO_RGBA, _UPPER),
            _box(spec.top_geom, (0, 0, 0.035), (0.033, 0.054, 0.044), _FRAME_RGBA, _UPPER),
            f'<site name="{spec.tracked_site}" pos="0 0 0" size="0.008" rgba="1 0.2 0.2 1"/>',
            # The GS-12 (hidden: group 4 is not drawn): any point of the rigid torso turns
            # at the same rate; its axes are the torso frame's (x forward, y left).
            f'<site name="{GYRO_SITE}" pos="0 0 -0.03" size="0.006" group="4"/>',
            '<camera name="front" pos="0.6 0 0" xyaxes="0 1 0 -0.2 0 1" mode="trackcom"/>',
        ]
    )


def create_arm(p: RobotParams, side: str) -> str:
    """Shoulder pitch (1/2) -> shoulder roll (3/4) -> elbow (5/6) -> hand."""
    s = -1.0 if side == "r" else 1.0
    ids = (1, 3, 5) if side == "r" else (2, 4, 6)
    k = p.mass_scale
    m = {n: v * k for n, v in ARM_LINK_MASSES.items()}
    return f"""
<body name="{side}_shoulder" pos="{_v(0, s * 0.032, 0)}">
  {_joint(p, ids[0])}
  {_inertial(m["shoulder_bracket"], (0.007, s * 0.022, 0), (0.025, 0.044, 0.03))}
  {_box(f"{side}_shoulder_g", (0.007, s * 0.022, 0), (0.025, 0.044, 0.03), _FRAME_RGBA, _UPPER)}
  <body name="{side}_upper_arm" pos="{_v(0.014, s * 0.044, 0)}">
    {_joint(p, ids[1])}
    {_inertial(m["upper_arm"], (0, s * 0.034, 0), (0.035, 0.0675, 0.032))}
    {_box(f"{side}_upper_arm_g", (0, s * 0.034, 0), (0.035, 0.0675, 0.032), _SERVO_RGBA, _UPPER)}
    <body name="{side}_forearm" pos="{_v(0, s * 0.0675, 0)}">
      {_joint(p, ids[2])}
      {_inertial(m["forearm"], (0, s * 0.04, 0), (0.032, 0.10, 0.035))}
      {_box(f"{side}_forearm_g", (0, s * 0.05, 0), (0.03, 0.10, 0.03), _FRAME_RGBA, _UPPER)}
    </body>
  </body>
</body>"""


def create_leg(p: RobotParams, side: str, leg: LegBuild = TYPE_A) -> str:
    """Hip yaw (7/8) -> hip roll (9/10) -> hip pitch (11/12) -> knee (13/14)
    -> ankle pitch (15/16) -> ankle roll (17/18) -> foot with its sole plate.

    Thigh and shin boxes are the Type A's, stretched along z by the build's lengths."""
    spec = p.spec
    s = -1.0 if side == "r" else 1.0
    off = 0 if side == "r" else 1
    ids = [7 + off, 9 + off, 11 + off, 13 + off, 15 + off, 17 + off]
    k = p.mass_scale
    m = {n: v * k for n, v in leg.leg_link_masses.items()}
    grp = _RIGHT_LEG if side == "r" else _LEFT_LEG
    _FRAME, _SERVO = _FRAME_RGBA, _SERVO_RGBA  # noqa: N806 -- short names for the boxes
    thigh = leg.thigh_length_m
    shin = leg.shin_length_m if p.shin_length_m is None else p.shin_length_m
    tz = thigh / THIGH_LENGTH_M  # 1.0 exactly on the Type A
    sz = leg.shin_length_m / _SHIN_LENGTH_M
    sole_z = -0.0277  # sole box centre below the ankle axes (fact sheet: 27.7 mm)
    fx = p.foot_x_offset_m
    sole_size = (0.101, 0.061, 0.009)
    sole_bottom = sole_z - sole_size[2] / 2
    friction = f' friction="{p.floor_friction:.10g} 0.005 0.0001"'
    return f"""
<body name="{side}_hip_yaw" pos="{_v(0, s * 0.0385, -0.0655)}">
  {_joint(p, ids[0])}
  {_inertial(m["hip_yaw_bracket"], (0, 0, -0.025), (0.03, 0.035, 0.05))}
  <body name="{side}_hip" pos="0 0 -0.05">
    {_joint(p, ids[1])}
    {_joint(p, ids[2])}
    {_inertial(m["hip_block"], (-0.008, 0, 0), (0.05, 0.035, 0.04))}
    {_box(f"{side}_hip_g", (-0.008, 0, 0), (0.05, 0.035, 0.04), _SERVO_RGBA, grp)}
    <body name="{side}_thigh" pos="0 0 0">
      {_inertial(m["thigh"], (-0.007, 0, -thigh / 2), (0.03, 0.035, thigh))}
      {_box(f"{side}_thigh_g", (-0.007, 0, -0.04 * tz), (0.028, 0.036, 0.05 * tz), _FRAME, grp)}
      <body name="{side}_shin" pos="{_v(-0.0145, 0, -thigh)}">
        {_joint(p, ids[3])}
        {_inertial(m["shin"], (0.005, 0, -0.03 * sz), (0.035, 0.035, 0.05 * sz))}
        {_box(f"{side}_shin_g", (0.007, 0, -0.035 * sz), (0.035, 0.036, 0.05 * sz), _SERVO, grp)}
        <body name="{side}_ankle" pos="{_v(0.0145, 0, -shin)}">
          {_joint(p, ids[4])}
          {_joint(p, ids[5])}
          {_inertial(m["ankle_block"], (-0.008, 0, 0), (0.05, 0.035, 0.04))}
          {_box(f"{side}_ankle_g", (-0.008, 0, 0.005), (0.05, 0.035, 0.035), _SERVO_RGBA, grp)}
          <body name="{side}_foot" pos="0 0 0">
            {_inertial(m["foot"], (fx, 0, sole_z + 0.004), (0.101, 0.061, 0.015))}
            {_box(spec.foot_geoms[off], (fx, 0, sole_z), sole_size, _SOLE_RGBA, grp, friction)}
            <site name="{spec.sole_sites[off]}" pos="{_v(fx, 0, sole_bottom)}" size="0.005"/>
          </body>
        </body>
      </body>
    </body>
  </body>
</body>"""


def create_sensors(spec: RobotSpec) -> str:
    """P position, torso orientation, per-foot and whole-robot ground contact, servo forces,
    and last the torso's angular velocity (the gyro; sensors never change the physics)."""
    floor, torso, p_site = spec.floor_geom, spec.torso_body, spec.tracked_site
    rows = [
        f'<framepos name="{spec.tracked_pos_sensor}" objtype="site" objname="{p_site}"/>',
        f'<framequat name="{spec.torso_quat_sensor}" objtype="body" objname="{torso}"/>',
    ]
    for name, geom in zip(spec.foot_contact_sensors, spec.foot_geoms, strict=True):
        rows.append(
            f'<contact name="{name}" geom1="{floor}" geom2="{geom}" '
            'data="found force pos" reduce="netforce"/>'
        )
    rows.append(
        f'<contact name="{spec.ground_contact_sensor}" geom1="{floor}" subtree2="{torso}" '
        'data="found force pos" reduce="netforce"/>'
    )
    for site in spec.sole_sites:
        rows.append(f'<framepos name="{site}" objtype="site" objname="{site}"/>')
    # Joint angles and velocities as sensors too, so that every recorded quantity of a
    # step refers to the same instant (mj_step computes sensors before integrating).
    for sensor, name in zip(spec.joint_sensors("pos"), spec.joint_names, strict=True):
        rows.append(f'<jointpos name="{sensor}" joint="{name}"/>')
    for sensor, name in zip(spec.joint_sensors("vel"), spec.joint_names, strict=True):
        rows.append(f'<jointvel name="{sensor}" joint="{name}"/>')
    for sensor, name in zip(spec.joint_sensors("frc"), spec.joint_names, strict=True):
        rows.append(f'<jointactuatorfrc name="{sensor}" joint="{name}"/>')
    # Last, so that every sensor before it keeps its columns in sensordata.
    rows.append(f'<gyro name="{GYRO_SENSOR}" site="{GYRO_SITE}"/>')
    return "\n".join(rows)


def build_xml(params: RobotParams, leg: LegBuild = TYPE_A) -> str:
    """MJCF text of the robot ``params.name`` on a flat floor, with the given legs."""
    p = params
    spec = p.spec
    sv = p.servo
    # Euler integrates joint damping (the servos' back-EMF) implicitly; the position
    # actuators have no velocity gain, so implicitfast would add cost and nothing else
    # (same metrics to 3 decimals, ~12 % slower per step, measured).
    return f"""<mujoco model="{leg.model_name}">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{p.sim_dt:.10g}" integrator="Euler" solver="Newton" iterations="50"
    gravity="{_v(*p.gravity)}"/>
  <default>
    <joint damping="{sv.damping_nms_per_rad:.10g}" armature="{sv.armature_kgm2:.10g}"
      frictionloss="{sv.frictionloss_nm:.10g}"/>
    <geom condim="3" friction="{p.floor_friction:.10g} 0.005 0.0001" solref="0.004 1"/>
  </default>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.76 0.66" rgb2="0.72 0.66 0.56"
      width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.95 0.95 1"
      width="256" height="256"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0.3 0.2 -1" directional="true"/>
    <geom name="{spec.floor_geom}" type="plane" size="0 0 0.05" material="floor"
      contype="{_FLOOR[0]}" conaffinity="{_FLOOR[1]}"/>
    <body name="{spec.torso_body}" pos="0 0 {STAND_HEIGHT_M if p.on_stand else 0.3:.10g}">
      {"" if p.on_stand else '<freejoint name="root"/>'}
{create_torso(p)}
{create_arm(p, "r")}
{create_arm(p, "l")}
{create_leg(p, "r", leg)}
{create_leg(p, "l", leg)}
    </body>
  </worldbody>
  <actuator>
{create_actuators(p)}
  </actuator>
  <sensor>
{create_sensors(spec)}
  </sensor>
</mujoco>
"""
