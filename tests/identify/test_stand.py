"""The stand model (RobotParams.on_stand) and the parameters identify adds."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from evogait.robot import pose
from evogait.robot.build import build_model, build_xml
from evogait.robot.params import RobotParams, ServoParams


def test_default_model_keeps_its_free_joint_and_damping():
    p = RobotParams()
    assert '<freejoint name="root"/>' in build_xml(p)
    assert build_xml(p) == build_xml(replace(p, on_stand=False))
    s = ServoParams()
    assert s.damping_nms_per_rad == s.stall_torque_nm / s.no_load_speed_rad_s
    assert replace(s, damping_scale=2.0).damping_nms_per_rad == 2 * s.damping_nms_per_rad


def test_on_stand_the_robot_hangs_clear_of_the_floor():
    p = RobotParams(on_stand=True)
    model = build_model(p)
    assert model.nq == p.spec.num_servos  # no free joint: the joints are all of qpos
    data = mujoco.MjData(model)
    data.qpos[:] = pose.place_on_floor(model, pose.ready_pose_rad(p.spec))
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert data.ncon == 0
    soles = [data.site(s).xpos[2] for s in p.spec.sole_sites]
    assert min(soles) > 0.1
    assert np.isfinite(data.qpos).all()
