"""Poses on the floor: joint indexing in servo order, placing the robot, fall limits.

Each function takes the robot's spec as ``robot``; None means the registered robot the
model was built from (``evogait.robot.robot_of_model``).
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from evogait import ax12
from evogait.robot import default_robot, robot_of_model
from evogait.robot.spec import RobotSpec


def _spec(model: mujoco.MjModel, robot: RobotSpec | None) -> RobotSpec:
    return robot_of_model(model) if robot is None else robot


@functools.lru_cache(maxsize=16)
def _indices(model: mujoco.MjModel, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    qadr = np.array([model.joint(n).qposadr[0] for n in robot.joint_names])
    vadr = np.array([model.joint(n).dofadr[0] for n in robot.joint_names])
    return qadr, vadr


def qpos_index(model: mujoco.MjModel, robot: RobotSpec | None = None) -> np.ndarray:
    """qpos address of each servo joint in servo order (qpos follows the kinematic tree)."""
    return _indices(model, _spec(model, robot))[0]


def qvel_index(model: mujoco.MjModel, robot: RobotSpec | None = None) -> np.ndarray:
    """qvel address of each servo joint in servo order."""
    return _indices(model, _spec(model, robot))[1]


def ready_pose_rad(robot: RobotSpec | None = None) -> np.ndarray:
    """The robot's ready pose (Type A: Robotis Walk Ready, MTN page 31) in rad, servo order."""
    spec = robot or default_robot()
    return ax12.ticks_to_rad(np.array(spec.ready_pose_ticks, dtype=float), None, spec)


def _sole_corners_z(model: mujoco.MjModel, data: mujoco.MjData, robot: RobotSpec) -> float:
    lowest = np.inf
    for name in robot.foot_geoms:
        g = model.geom(name)
        gd = data.geom(name)
        half = g.size
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        corners = gd.xpos + (signs * half) @ gd.xmat.reshape(3, 3).T
        lowest = min(lowest, corners[:, 2].min())
    return float(lowest)


def place_on_floor(
    model: mujoco.MjModel, joints_rad: np.ndarray, robot: RobotSpec | None = None
) -> np.ndarray:
    """qpos with the given joint angles, the soles level on average and touching the floor
    (a model on the stand, without a free joint: just the joint angles).

    The torso is tilted (pitch and roll only; heading stays +x) so that the mean of the
    two sole normals points up, then lowered until the lowest sole corner is at z = 0.

    Args:
      model: compiled robot model.
      joints_rad: (num_servos,) joint angles in servo order.
      robot: the model's spec; None = looked up from the model.

    Returns:
      (nq,) qpos.
    """
    spec = _spec(model, robot)
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    qpos[qpos_index(model, spec)] = joints_rad
    if model.njnt == 0 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
        return qpos  # on the stand (``RobotParams.on_stand``): only the joints move
    qpos[0:3] = (0.0, 0.0, 0.5)
    qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    normal = sum(data.body(b).xmat.reshape(3, 3)[:, 2] for b in spec.foot_bodies)
    normal /= np.linalg.norm(normal)
    axis = np.cross(normal, [0.0, 0.0, 1.0])
    sin_a, cos_a = np.linalg.norm(axis), normal[2]
    if sin_a > 1e-12:
        quat = np.zeros(4)
        mujoco.mju_axisAngle2Quat(quat, axis / sin_a, np.arctan2(sin_a, cos_a))
        qpos[3:7] = quat
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    qpos[2] -= _sole_corners_z(model, data, spec)
    return qpos


def p_height_ready_m(model: mujoco.MjModel, robot: RobotSpec | None = None) -> float:
    """Height of the tracked point P with the robot standing in the ready pose."""
    return _p_height_ready_m(model, _spec(model, robot))


@functools.lru_cache(maxsize=16)
def _p_height_ready_m(model: mujoco.MjModel, robot: RobotSpec) -> float:
    data = mujoco.MjData(model)
    data.qpos[:] = place_on_floor(model, ready_pose_rad(robot), robot)
    mujoco.mj_kinematics(model, data)
    return float(data.site(robot.tracked_site).xpos[2])


# The thesis (eq. 4.2) called its robot fallen when P dropped below 0.25 and then took
# 0.35 off the fitness: 0.35 is the distance a falling robot gains, about P's height,
# and 0.25 / 0.35 = 0.714 = cos(44 deg) puts the tipping point at a 44-degree lean.
# This model keeps both ratios to its own P height.
FALL_HEIGHT_RATIO = 0.25 / 0.35


def fall_limits(model: mujoco.MjModel, robot: RobotSpec | None = None) -> tuple[float, float]:
    """(z_fall_m, penalty_m): P height below which the robot has fallen, and the penalty."""
    h = p_height_ready_m(model, robot)
    return FALL_HEIGHT_RATIO * h, h
