"""What the controller sends and when the servo acts on it: timing, ticks, noise, speed.

The servo's torque law itself is in the MJCF actuators (``robot.actuators``); here is
the open-loop part of the chain, in order: the controller samples the gait every
control period (aligned to the gait's cycle), adds goal noise, rounds to whole ticks;
each goal reaches the servo its latency later (each servo its own, if the units
differ), where it is held until the next one, and lands offset by that servo's zero
error; the servo's own goal then travels toward it at most at the moving speed.
"""

from __future__ import annotations

import math

import numpy as np

from evogait import units
from evogait.robot.params import RobotParams


def control_period(period_s: float, control_period_s: float) -> float:
    """The controller's step for a gait of ``period_s``: a whole number of steps per cycle
    (as ``transfer.playback`` cuts a cycle), about ``control_period_s``; 0 = continuous."""
    if control_period_s <= 0:
        return 0.0
    return period_s / max(1, math.floor(period_s / control_period_s + 0.5))


class GoalSchedule:
    """Goals a gait's servos act on at given times, for one robot variant.

    Each servo has its own latency (``ServoParams.latency_of``: the common ``latency_s``
    unless a unit has its own), so column j of the goals is the controller's goal of
    gait time t - latency_j: a spread of latencies shifts the servos against one another,
    where a common one only shifts time. A servo's zero offset
    (``ServoParams.zero_offset_ticks_of``) is added where the goal meets the servo, after
    the goal register's whole ticks: the joint settles that many ticks off the goal.

    Attributes:
      latency_s: the common latency in s (the smallest servo's when they differ).
      latencies_s: (J,) each servo's latency in s, the robot's servo order.
      control_step_s: the controller's step in s (0: continuous).
      step_s: the step at which every servo's goal changes together: the controller's
        step when all latencies are equal, else 0 (the goals of different servos change
        at different physics steps, so a consumer that holds one row of goals per tick,
        as the Warp rollout's tick table does, must take every step as its own row).

    Args:
      gait: has ``joint_targets(time_s) -> (n, J)`` in rad and ``period_s``.
      params: the robot (servo timing, quantisation, goal noise, per-servo latency and
        zero offset).
      start_s: earliest gait time asked for (negative: the settle phase before the gait).
      end_s: latest gait time the gait plays (later times hold its end).
    """

    def __init__(self, gait, params: RobotParams, start_s: float, end_s: float):
        sv = params.servo
        self.gait, self.spec = gait, params.spec
        ids = self.spec.servo_ids
        self.latencies_s = np.array([sv.latency_of(i) for i in ids], dtype=float)
        self.latency_s = float(self.latencies_s.min())
        # Columns by latency, the servo order kept: one group unless units differ.
        groups: dict[float, list[int]] = {}
        for col, lat in enumerate(self.latencies_s.tolist()):
            groups.setdefault(lat, []).append(col)
        self._groups = [(lat, np.array(cols)) for lat, cols in groups.items()]
        self.control_step_s = control_period(float(gait.period_s), float(sv.control_period_s))
        self.step_s = self.control_step_s if len(self._groups) == 1 else 0.0
        self.quantise = bool(sv.quantise_goals)
        self.end_s = float(end_s)
        offsets = np.array([sv.zero_offset_ticks_of(i) for i in ids], dtype=float)
        self.zero_offset_ticks = offsets if offsets.any() else None
        noise = params.disturbance
        self.noise = None
        if noise.goal_noise_rad > 0:
            # One draw per controller step from the earliest to the last.
            step = self.control_step_s if self.control_step_s > 0 else params.sim_dt
            self._k0 = math.ceil((float(sv.latency_s) - start_s) / step) + 1
            count = self._k0 + math.ceil(end_s / step) + 2
            rng = np.random.default_rng([int(noise.seed), 1])
            self.noise = rng.normal(0.0, noise.goal_noise_rad, (count, self.spec.num_servos))
            # A servo later than the common latency reaches further back: its earlier
            # steps draw after the others, so every step keeps the noise it had.
            early = math.ceil((float(self.latencies_s.max()) - start_s) / step) + 1 - self._k0
            if early > 0:
                before = rng.normal(0.0, noise.goal_noise_rad, (early, self.spec.num_servos))
                self.noise = np.concatenate([before[::-1], self.noise])
                self._k0 += early
            self._noise_step = step

    def _sent(self, t_gait: np.ndarray) -> np.ndarray:
        """(n, J) goals with noise, before ticks: servo j's from gait time t - latency_j."""
        lat = np.array([latency for latency, _ in self._groups])
        t = t_gait[None, :] - lat[:, None]  # (G, n): each latency group's clock
        if self.control_step_s > 0:
            k = np.floor(t / self.control_step_s + 1e-9)
            t = k * self.control_step_s
        sample = np.clip(t, 0.0, self.end_s)
        rows = None
        if self.noise is not None:
            k = np.floor(t / self._noise_step + 1e-9).astype(int) + self._k0
            rows = np.clip(k, 0, len(self.noise) - 1)
        if len(self._groups) == 1:  # every servo alike: the plain chain
            goal = self.gait.joint_targets(sample[0])
            return goal if rows is None else goal + self.noise[rows[0]]
        # The groups' times share the controller's grid: each time is sampled once.
        times, where = np.unique(sample, return_inverse=True)
        targets = self.gait.joint_targets(times)
        where = where.reshape(sample.shape)
        out = np.empty((len(t_gait), targets.shape[-1]))
        for g, (_, cols) in enumerate(self._groups):
            out[:, cols] = targets[where[g][:, None], cols]
            if rows is not None:
                out[:, cols] += self.noise[rows[g][:, None], cols]
        return out

    def goals(self, t_gait: np.ndarray) -> np.ndarray:
        """(n, J) goals in rad the servos act on at gait times ``t_gait`` (s)."""
        goal = self._sent(np.asarray(t_gait, dtype=float))
        if self.quantise:
            ids = np.asarray(self.spec.servo_ids)
            ticks = np.round(units.rad_to_ticks(goal, ids, robot=self.spec))
            if self.zero_offset_ticks is not None:
                ticks = ticks + self.zero_offset_ticks
            goal = units.ticks_to_rad(ticks, ids, robot=self.spec)
        elif self.zero_offset_ticks is not None:
            goal = goal + self.zero_offset_ticks * units.RAD_PER_TICK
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
