"""What the controller sends and when the servo acts on it: timing, ticks, noise, speed.

The servo's torque law itself is in the MJCF actuators (``robot.actuators``); here is
the open-loop part of the chain, in order: the controller samples the gait every
control period (aligned to the gait's cycle), adds goal noise, rounds to whole ticks;
each goal reaches the servo ``latency_s`` later, where it is held until the next one;
the servo's own goal then travels toward it at most at the moving speed.
"""

from __future__ import annotations

import math

import numpy as np

from evogait import units
from evogait.robot.params import RobotParams


def control_period(period_s: float, control_period_s: float) -> float:
    """The controller's step for a gait of ``period_s``: a whole number of steps per cycle
    (as ``hardware.plan`` cuts a cycle), about ``control_period_s``; 0 = continuous."""
    if control_period_s <= 0:
        return 0.0
    return period_s / max(1, math.floor(period_s / control_period_s + 0.5))


class GoalSchedule:
    """Goals a gait's servos act on at given times, for one robot variant.

    Args:
      gait: has ``joint_targets(time_s) -> (n, J)`` in rad and ``period_s``.
      params: the robot (servo timing, quantisation, goal noise).
      start_s: earliest gait time asked for (negative: the settle phase before the gait).
      end_s: latest gait time the gait plays (later times hold its end).
    """

    def __init__(self, gait, params: RobotParams, start_s: float, end_s: float):
        sv = params.servo
        self.gait, self.spec = gait, params.spec
        self.latency_s = float(sv.latency_s)
        self.step_s = control_period(float(gait.period_s), float(sv.control_period_s))
        self.quantise = bool(sv.quantise_goals)
        self.end_s = float(end_s)
        noise = params.disturbance
        self.noise = None
        if noise.goal_noise_rad > 0:
            # One draw per controller step from the earliest to the last.
            step = self.step_s if self.step_s > 0 else params.sim_dt
            self._k0 = math.ceil((self.latency_s - start_s) / step) + 1
            count = self._k0 + math.ceil(end_s / step) + 2
            rng = np.random.default_rng([int(noise.seed), 1])
            self.noise = rng.normal(0.0, noise.goal_noise_rad, (count, self.spec.num_servos))
            self._noise_step = step

    def goals(self, t_gait: np.ndarray) -> np.ndarray:
        """(n, J) goals in rad the servos act on at gait times ``t_gait`` (s)."""
        t = np.asarray(t_gait, dtype=float) - self.latency_s
        if self.step_s > 0:
            k = np.floor(t / self.step_s + 1e-9)
            t = k * self.step_s
        sample = np.clip(t, 0.0, self.end_s)
        goal = self.gait.joint_targets(sample)
        if self.noise is not None:
            k = np.floor(t / self._noise_step + 1e-9).astype(int) + self._k0
            goal = goal + self.noise[np.clip(k, 0, len(self.noise) - 1)]
        if self.quantise:
            ids = np.asarray(self.spec.servo_ids)
            ticks = np.round(units.rad_to_ticks(goal, ids, robot=self.spec))
            goal = units.ticks_to_rad(ticks, ids, robot=self.spec)
        return goal


def command_profile(
    goal: np.ndarray, start: np.ndarray, speed_rad_s: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Speed-limited command sequence.

    Like the real servo, the position the motor chases moves toward the goal by at most
    ``speed_rad_s * dt`` per step; with an infinite speed (moving speed 0 = "as fast as
    the motor can") the command is the goal and the motor's own torque-speed line is the
    only limit.

    Args:
      goal: (batch, nstep, nu) goal angles in rad per physics step.
      start: (batch, nu) command before the first step.
      speed_rad_s: top speed of the command in rad/s (inf for no limit).
      dt: physics step in s.

    Returns:
      (command (batch, nstep, nu), last command (batch, nu)).
    """
    if not np.isfinite(speed_rad_s):
        return goal, goal[:, -1].copy()
    step = speed_rad_s * dt
    out = np.empty_like(goal)
    c = start.astype(float).copy()
    for k in range(goal.shape[1]):
        c += np.clip(goal[:, k] - c, -step, step)
        out[:, k] = c
    return out, c.copy()
