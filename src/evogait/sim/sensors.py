"""The robot's named sensors in MuJoCo's ``sensordata``, and the Trajectory built from them.

``SensorLayout`` says where each reading of a robot (the tracked point P, the torso
quaternion, joint positions, speeds and forces, foot and ground contacts, sole sites) lies
in a row of ``sensordata``; ``trajectory_from_samples`` turns the rows a rollout recorded
every ``record_dt`` into a ``Trajectory``. ``sim.rollout`` (CPU), ``sim.warp_rollout``
(Warp) and ``envs.walk`` (the Gymnasium environment) all record through these two, so
their trajectories are scored alike.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from evogait.robot.spec import RobotSpec
from evogait.sim.scenario import Scenario
from evogait.sim.trajectory import Trajectory


class HasPeriod(Protocol):
    """What a trajectory needs of its gait: the period of one cycle in s."""

    period_s: float


class SensorLayout:
    """Columns of the robot's named sensors in ``sensordata``.

    Args:
      model: the compiled robot model.
      robot: the robot spec naming its sensors.

    Attributes:
      p_pos: slice of the tracked point P (x, y, z).
      torso_quat: slice of the torso quaternion (w, x, y, z).
      feet: slices of the (right, left) foot contact sensors ('found force pos').
      ground: slice of the whole ground-contact sensor.
      soles: slices of the sole sites' positions.
      qpos, qvel, force: column indices of the joint positions, speeds and actuator
        forces, servo order.
    """

    def __init__(self, model: mujoco.MjModel, robot: RobotSpec):
        self._model = model
        cols = self.cols

        def block(kind: str) -> np.ndarray:
            names = robot.joint_sensors(kind)
            return np.concatenate([np.arange(cols(n).start, cols(n).stop) for n in names])

        self.p_pos = cols(robot.tracked_pos_sensor)
        self.torso_quat = cols(robot.torso_quat_sensor)
        self.feet = [cols(n) for n in robot.foot_contact_sensors]
        self.ground = cols(robot.ground_contact_sensor)
        self.soles = [cols(n) for n in robot.sole_sites]
        self.qpos = block("pos")
        self.qvel = block("vel")
        self.force = block("frc")

    def step_record(self, sd: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(vertical force on each foot (n, 2) in N, height of P (n,) in m) of the ``rows``
        (a boolean mask) of ``sd``, float32: the walk check's per-step record
        (``evogait.walkcheck``). Only those three columns are copied."""
        cols = [s.start + 3 for s in self.feet] + [self.p_pos.start + 2]  # (found, fx, fy, fz)
        picked = sd[:, cols][rows].astype(np.float32)
        return picked[:, :2], picked[:, 2]

    def cols(self, name: str) -> slice:
        """The columns of the model's sensor ``name``.

        Args:
          name: a sensor of the model.

        Returns:
          Its slice of a ``sensordata`` row.
        """
        s = self._model.sensor(name)
        return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))


def _contact(sd: np.ndarray, cols: slice) -> tuple[np.ndarray, np.ndarray]:
    """(force (n, 3), centre of pressure (n, 3) or NaN) of a 'found force pos' netforce sensor."""
    block = sd[:, cols]
    found = block[:, 0] > 0
    force = block[:, 1:4]
    pos = np.where(found[:, None], block[:, 4:7], np.nan)
    return force, pos


def trajectory_from_samples(
    sd: np.ndarray,
    target: np.ndarray,
    layout: SensorLayout,
    sc: Scenario,
    gait: HasPeriod,
    unstable: bool,
    error: str | None,
    record_dt: float,
    sim_steps: int,
    play_s: float,
    steps: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> Trajectory:
    """The ``Trajectory`` of one rollout's recorded ``sensordata`` rows.

    Args:
      sd: (N, nsensordata) the rows recorded every ``record_dt`` from gait time 0.
      target: (N, J) the goals the gait commanded at those samples, in rad.
      layout: where the readings lie in a row.
      sc: the scenario played (its robot's servo damping, cycles, timing).
      gait: the gait played (its ``period_s``).
      unstable: whether the rollout went numerically unstable or non-physical.
      error: why, or None.
      record_dt: time between samples in s.
      sim_steps: physics steps the rollout took.
      play_s: the gait time the rollout was to cover (cycles x period, or duration_s).
      steps: the per-step record (foot_z (M, 2), height (M,), dt), or None.

    Returns:
      The trajectory, its servo torque including the back-EMF term.
    """
    qvel = sd[:, layout.qvel]
    # The servo's output torque includes its back-EMF term (modelled as joint damping).
    torque = sd[:, layout.force] - sc.robot.servo.damping_nms_per_rad * qvel
    feet = [_contact(sd, cols) for cols in layout.feet]
    ground_force, zmp = _contact(sd, layout.ground)
    del ground_force
    return Trajectory(
        time_s=np.arange(sd.shape[0]) * record_dt,
        p_pos=sd[:, layout.p_pos],
        torso_quat=sd[:, layout.torso_quat],
        qpos=sd[:, layout.qpos],
        qvel=qvel,
        torque=torque,
        target=target,
        foot_force=np.stack([f for f, _ in feet], axis=1),
        cop=np.stack([c for _, c in feet], axis=1),
        zmp=zmp,
        sole_pos=np.stack([sd[:, s] for s in layout.soles], axis=1),
        period_s=float(gait.period_s),
        num_cycles=sc.num_cycles,
        mass_kg=float(sc.robot.mass_kg),
        unstable=unstable,
        error=error,
        extra={"sim_steps": sim_steps, "play_s": play_s, "timed": sc.duration_s is not None},
        **(
            {}
            if steps is None
            else {"step_foot_z": steps[0], "step_height": steps[1], "step_dt_s": steps[2]}
        ),
    )
