"""AX-12A moving-speed limit: the commanded position travels toward the goal at most this fast."""

from __future__ import annotations

import numpy as np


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
