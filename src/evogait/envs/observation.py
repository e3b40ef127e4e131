"""What the policy reads: the AX-12 registers, torso, gyro and feet as one float32 vector.

Observation (2 J + 8 values; J = 18 servos on the Type A, in the robot's servo order):
present position of each servo in whole ticks less its zero offset, present speed in
signed whole units of 0.111 rpm, the torso quaternion (w, x, y, z), the GS-12 gyro
(pitch, roll) ADC counts and foot contact (right, left), 1.0 on the floor.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from evogait import units
from evogait.robot.spec import RobotSpec
from evogait.sim.sensors import SensorLayout

SPEED_UNIT_RAD_S = 0.111 * 2.0 * np.pi / 60.0
"""One unit of the AX-12 present-speed register (address 38): 0.111 rpm."""
SPEED_MAX_UNITS = 1023
"""Largest magnitude of the present-speed register (bit 10 is the direction)."""
GYRO_MAX_COUNTS = 1023
"""The CM-530's 10-bit ADC (``sim.gyro.ADC_MAX``)."""


def observation_space(robot: RobotSpec) -> gym.spaces.Box:
    """The float32 box of ``observe``'s vectors on ``robot``.

    Args:
      robot: the robot spec (its servos' tick limits).

    Returns:
      The (2 J + 8,) observation space.
    """
    j = robot.num_servos
    lo_ticks, hi_ticks = units.tick_limits(robot=robot)
    q = np.float32
    low = np.concatenate([lo_ticks, np.full(j, -SPEED_MAX_UNITS), -np.ones(4), np.zeros(4)]).astype(
        q
    )
    high = np.concatenate(
        [hi_ticks, np.full(j, SPEED_MAX_UNITS), np.ones(4), np.full(2, GYRO_MAX_COUNTS)]
    )
    high = np.concatenate([high, np.ones(2)]).astype(q)
    return gym.spaces.Box(low, high, dtype=q)


def observe(
    sd: np.ndarray,
    layout: SensorLayout,
    robot: RobotSpec,
    zero_offset_ticks: np.ndarray | None,
    gyro: tuple[float, float],
) -> np.ndarray:
    """The observation of one ``sensordata`` row.

    Args:
      sd: the row (the last physics step of the tick).
      layout: where the readings lie in it.
      robot: the robot spec (tick conversion and limits).
      zero_offset_ticks: (J,) the servos' zero offsets, or None.
      gyro: the gyro's (pitch, roll) reading in ADC counts.

    Returns:
      The (2 J + 8,) float32 observation.
    """
    lo_ticks, hi_ticks = units.tick_limits(robot=robot)
    ticks = units.rad_to_ticks(sd[layout.qpos], robot=robot)
    if zero_offset_ticks is not None:
        ticks = ticks - zero_offset_ticks
    ticks = np.clip(np.round(ticks), lo_ticks, hi_ticks)
    speed = np.clip(np.round(sd[layout.qvel] / SPEED_UNIT_RAD_S), -1023, 1023) + 0.0
    quat = np.clip(sd[layout.torso_quat], -1.0, 1.0)
    feet = np.array([float(sd[c][0] > 0) for c in layout.feet])
    return np.concatenate([ticks, speed, quat, np.array(gyro, float), feet]).astype(np.float32)
