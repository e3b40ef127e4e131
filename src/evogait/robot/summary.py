"""Human-readable summary of the compiled robot model (``evogait model``)."""

from __future__ import annotations

import mujoco
import numpy as np

from evogait import units
from evogait.robot import constants as C
from evogait.robot import pose


def model_summary(model: mujoco.MjModel) -> dict:
    """Bodies, joints with Robotis IDs, actuators, total mass and standing heights.

    Returns:
      JSON-ready dict.
    """
    data = mujoco.MjData(model)
    data.qpos[:] = pose.place_on_floor(model, np.zeros(C.NUM_JOINTS))
    mujoco.mj_kinematics(model, data)
    head = data.geom("head")
    top = float(head.xpos[2] + model.geom("head").size[2])
    z_fall, penalty = pose.fall_limits(model)
    joints = []
    for sid, name in zip(C.SERVO_IDS, C.JOINT_NAMES, strict=True):
        jnt = model.joint(name)
        joints.append(
            {
                "id": sid,
                "name": name,
                "axis": [float(a) for a in jnt.axis],
                "zero_ticks": float(units.ZERO_TICKS[sid - 1]),
                "range_rad": [float(r) for r in jnt.range],
            }
        )
    return {
        "bodies": [
            {"name": model.body(i).name, "mass_kg": float(model.body_mass[i])}
            for i in range(1, model.nbody)
        ],
        "joints": joints,
        "actuators": [model.actuator(i).name for i in range(model.nu)],
        "total_mass_kg": float(model.body_subtreemass[1]),
        "standing_height_m": top,
        "p_height_ready_m": pose.p_height_ready_m(model),
        "fall_height_m": z_fall,
        "fall_penalty_m": penalty,
        "sim_dt_s": float(model.opt.timestep),
    }


def format_summary(s: dict) -> str:
    """Plain-text rendering of ``model_summary``."""
    lines = [
        "Robotis Bioloid Premium, Type A (MuJoCo model)",
        f"  total mass          {s['total_mass_kg']:.3f} kg",
        f"  standing height     {s['standing_height_m'] * 1000:.0f} mm"
        " (legs straight, top of head)",
        f"  P height, ready     {s['p_height_ready_m'] * 1000:.0f} mm"
        f"  (fall below {s['fall_height_m'] * 1000:.0f} mm, penalty {s['fall_penalty_m']:.3f} m)",
        f"  physics step        {s['sim_dt_s'] * 1000:g} ms",
        f"  bodies ({len(s['bodies'])}):",
    ]
    lines += [f"    {b['name']:<18} {b['mass_kg'] * 1000:7.1f} g" for b in s["bodies"]]
    lines.append(f"  joints / actuators ({len(s['joints'])}, Robotis ID order):")
    for j in s["joints"]:
        ax = "".join(f"{a:+.0f}" for a in j["axis"])
        lines.append(
            f"    ID {j['id']:>2}  {j['name']:<17} axis ({ax})  zero at {j['zero_ticks']:.0f} ticks"
        )
    return "\n".join(lines)
