"""What a driver knows of a steering set: each role's effect, measured once.

``measure_effects`` plays every role of a set once from the ready pose as a drive plays
it (ramp, fade-in cycle, two plain cycles, fade-out cycle, ramp back, stand) on one robot
and returns how far each piece carries it (``controller.RoleEffect``), what the
goal-seeking controller predicts with; ``steer.drive`` uses it and the helpers here (the
torso's heading, the drive's compliance, a drive's timeline).
"""

from __future__ import annotations

import math

import numpy as np

from evogait.errors import InputError
from evogait.robot.params import RobotParams
from evogait.steer.controller import Delta, RoleEffect
from evogait.steer.gaitset import ROLES, GaitSet
from evogait.steer.timeline import Timeline, mean_pose, ready_pose, speed_cap_rad_s
from evogait.transfer.calibration import DEFAULT_SPEED_CAP

LEAD_S = 0.5
"""The ready pose held at the start of the timeline (at least two chunks)."""
STAND_S = 0.5
"""How long the robot stands in the ready pose after stopping before the drive ends."""


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """Heading of the torso's x axis on the floor (rad, counter-clockwise), as
    ``metrics._yaw`` computes it, of (..., 4) quaternions (w, x, y, z)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))


def set_compliance(gaits: GaitSet) -> dict[int, int] | None:
    """The compliance slopes a drive plays with: the simulator plays one set of slopes
    for a whole rollout, so the forward gait's (the one walked most), else the first
    role's that sets any, else None (the robot's)."""
    for role in ("forward", *ROLES):
        slopes = getattr(gaits[role], "compliance", None)
        if slopes:
            return dict(slopes)
    return None


def new_timeline(gaits: GaitSet, speed_cap: int, horizon_s: float | None) -> Timeline:
    spec = gaits.spec
    tl = Timeline(ready_pose(spec), speed_cap_rad_s(speed_cap), spec, horizon_s=horizon_s)
    tl.compliance = set_compliance(gaits)
    return tl


def check_robot(gaits: GaitSet, params: RobotParams) -> None:
    if not gaits.spec.shares_servos(params.spec):
        raise InputError(
            f"the steering set {gaits.name} is for robot {gaits.spec.name}, whose servos "
            f"differ from {params.spec.name}'s"
        )


# ------------------------------------------------------------------ effects
def body_delta(a: np.ndarray, b: np.ndarray) -> Delta:
    """The move from pose a to pose b ((x, y, yaw), yaw unwrapped) in a's frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    ex, ey = b[0] - a[0], b[1] - a[1]
    return Delta(float(c * ex + s * ey), float(-s * ex + c * ey), float(b[2] - a[2]))


def measure_effects(
    gaits: GaitSet, params: RobotParams, speed_cap: int = DEFAULT_SPEED_CAP
) -> dict[str, RoleEffect]:
    """How far each role's pieces carry the robot ``params`` (controller ``Effects``).

    Each role plays once from the ready pose as a drive plays it: ramp to its mean pose,
    a fade-in cycle, two plain cycles, a fade-out cycle, a ramp to the ready pose held
    ``STAND_S``. A walking torso sways (the builtin forward's heading by about 10
    degrees each way within a cycle), so poses while a gait plays are cycle means:
    ``cycle`` is the move from the first plain cycle's mean pose to the second's, and
    the pose at the fade-in's end (the fade-out's start) that mean carried half a cycle
    back (on); the standing poses are the samples at the pieces' ends. All six in one
    batch, with the drive's compliance.

    Raises InputError (one line) if a role falls on the way.
    """
    from evogait.metrics import fell
    from evogait.robot import pose
    from evogait.robot.build import build_model
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    check_robot(gaits, params)
    spec = gaits.spec
    timelines, marks = [], []
    for role in ROLES:
        g = gaits[role]
        tl = new_timeline(gaits, speed_cap, None)
        tl.hold(LEAD_S, "ready")
        tl.ramp_to(mean_pose(g), f"to {role}")
        t_in = tl.covered_s
        tl.loop(g, 1, fade_in=True, fade_out=False, label=f"{role} fade-in")
        t_cycle = tl.covered_s
        tl.loop(g, 2, fade_in=False, fade_out=False, label=role)
        t_out = tl.covered_s
        tl.loop(g, 1, fade_in=False, fade_out=True, label=f"{role} fade-out")
        t_exit = tl.covered_s
        tl.ramp_to(ready_pose(spec), "to ready")
        tl.hold(STAND_S, "stand")
        timelines.append(tl)
        marks.append((t_in, t_cycle, t_out, t_exit, tl.covered_s))
    longest = max(tl.covered_s for tl in timelines)
    scenario = Scenario(robot=params, duration_s=longest)
    with Simulator(1) as sim:
        trajs = sim.run(timelines, scenario)
    z_fall, _ = pose.fall_limits(build_model(params), params.spec)
    out = {}
    for role, traj, (t_in, t_cycle, t_out, t_exit, t_end) in zip(ROLES, trajs, marks, strict=True):
        if fell(traj, z_fall) or traj.unstable:
            raise InputError(f"{gaits.name}: {role} fell while its effect was measured")
        poses = np.column_stack(
            [traj.p_pos[:, 0], traj.p_pos[:, 1], np.unwrap(quat_yaw(traj.torso_quat))]
        )
        dt = float(traj.time_s[1] - traj.time_s[0])

        def at(t: float, poses=poses, dt=dt) -> np.ndarray:
            return poses[min(int(round(t / dt)), len(poses) - 1)]

        def mean(a: float, b: float, poses=poses, dt=dt) -> np.ndarray:
            return poses[int(round(a / dt)) : int(round(b / dt))].mean(axis=0)

        # The plain cycles' mean poses; carried half a cycle back and on, the mean-sense
        # poses at the boundaries (what the drive's averaged pose is too).
        m1, m2 = (
            mean(t_cycle, t_cycle + (t_out - t_cycle) / 2),
            mean(t_cycle + (t_out - t_cycle) / 2, t_out),
        )
        b_in, b_out = m1 - (m2 - m1) / 2, m2 + (m2 - m1) / 2
        out[role] = RoleEffect(
            fade_in=body_delta(at(t_in), b_in),
            cycle=body_delta(m1, m2),
            fade_out=body_delta(b_out, at(t_exit)),
            exit=body_delta(at(t_exit), at(t_end)),
        )
    return out
