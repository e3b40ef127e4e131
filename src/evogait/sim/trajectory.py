"""Trajectory: what one simulated gait leaves behind, sampled every ``record_dt``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Per-sample record of one rollout, from the start of the gait (t = 0).

    Sample k is the state at ``time_s[k]``. Arrays have the sample axis first. Joint
    axes (J = the robot's number of servos, 18 on the Bioloids) are in the robot spec's
    servo order (Robotis ID order: index 0 = ID 1). Foot axes are (right, left).
    World frame: x forward (the robot's initial heading), y left, z up, floor at z = 0.

    Attributes:
      time_s: (N,) sample times in s, starting at 0.
      p_pos: (N, 3) position of the tracked torso point P in m.
      torso_quat: (N, 4) torso orientation quaternion (w, x, y, z).
      qpos: (N, J) joint angles in rad.
      qvel: (N, J) joint velocities in rad/s.
      torque: (N, J) joint torque delivered by each servo in N*m.
      target: (N, J) goal angles the gait commands in rad (before the speed limit).
      foot_force: (N, 2, 3) ground reaction force on each foot, world frame, N.
      cop: (N, 2, 3) centre of pressure of each foot in m; NaN where the foot has no contact.
      zmp: (N, 3) ZMP = centre of pressure of the whole ground reaction on the floor, in m;
        NaN where nothing touches the floor.
      sole_pos: (N, 2, 3) centre of each sole plate in m.
      period_s: gait cycle period in s.
      num_cycles: number of gait cycles that were commanded.
      mass_kg: total robot mass in kg.
      unstable: True when the physics went numerically unstable (the rest is then
        truncated at the last good sample).
      error: short tag saying what went wrong, or None.
      step_foot_z: (M, 2) vertical ground force on each foot in N at every physics step
        from gait time 0 (float32; the walk check's record, ``evogait.walkcheck``), or
        None where the rollout keeps no per-step record (Warp, the Gymnasium env).
      step_height: (M,) height of P in m at the same steps (float32), or None.
      step_dt_s: time between those steps in s (the physics step).
    """

    time_s: np.ndarray
    p_pos: np.ndarray
    torso_quat: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    torque: np.ndarray
    target: np.ndarray
    foot_force: np.ndarray
    cop: np.ndarray
    zmp: np.ndarray
    sole_pos: np.ndarray
    period_s: float
    num_cycles: int
    mass_kg: float
    unstable: bool = False
    error: str | None = None
    extra: dict = field(default_factory=dict)
    step_foot_z: np.ndarray | None = None
    step_height: np.ndarray | None = None
    step_dt_s: float = 0.0

    @property
    def num_samples(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1]) if self.num_samples else 0.0
