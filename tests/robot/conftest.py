"""Shared model checks of the robot tests."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from evogait.robot import pose, robot_of_model
from evogait.robot.actuators import ctrl_of


def _assert_stands(model: mujoco.MjModel, seconds: float = 2.0) -> None:
    """Held in its ready pose on the floor, the robot stays up, upright and in place."""
    spec = robot_of_model(model)
    data = mujoco.MjData(model)
    ready = pose.ready_pose_rad(spec)
    data.qpos[:] = pose.place_on_floor(model, ready)
    data.ctrl[:] = ctrl_of(ready)
    z_fall, _ = pose.fall_limits(model)
    start = data.qpos[:3].copy()
    heights = []
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
        heights.append(data.site(spec.tracked_site).xpos[2])
    assert min(heights) > z_fall
    up = data.body(spec.torso_body).xmat.reshape(3, 3)[:, 2]
    assert up[2] > np.cos(np.deg2rad(20))  # upright within 20 degrees
    assert np.linalg.norm(data.qpos[:2] - start[:2]) < 0.01  # no sliding or walking off


@pytest.fixture
def assert_stands():
    """``assert_stands(model, seconds=2.0)``: the ready pose holds on the floor."""
    return _assert_stands
