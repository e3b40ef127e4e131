"""The walk check: does a gait keep a foot down, swing both feet, and stay upright?

A walk keeps a foot loaded: a gait whose feet bounce off the floor at every landing
lands hard (a shock to plastic gears at every strike) and plays differently on a robot
whose contacts are softer or stiffer than the model's. The check is measured at every
physics step (the rollout's ``Trajectory.step_foot_z`` and ``step_height``): sampled at
the recording's 20 ms, a 2.5-7.5 ms bounce looks like a 20-40 ms flight or is missed.

From gait time 0 to the end (or the fall), with a foot unloaded when its vertical
ground force is under ``UNLOADED_N``:

- ``airborne_share``: the share of the time with both feet unloaded;
- ``airborne_count`` and ``airborne_longest_s``: how many such separations (runs of
  consecutive steps) and the longest in s; ``airborne_per_s``, their rate;
- ``swing_share``: each foot's (right, left) share of the time unloaded;
- ``height_ratio``: the torso point's lowest height over its height at gait time 0.

A walk passes (``BARS``) when both feet are unloaded at most 2 % of the time, each foot
swings at least 20 % of the time, and the torso stays above 80 % of its starting height.
``shortfall`` is how far a check is from passing, 0 when it passes: the sum of each
bar's miss relative to the bar (both feet unloaded 4 %: 1.0); the fitness weighs it
(``[fitness] walk``).

Example:
  >>> import numpy as np
  >>> dt = 0.0025
  >>> right = np.r_[np.full(200, 5.0), np.zeros(200)]   # feet take turns, 0.5 s each
  >>> feet = np.stack([right, right[::-1]], axis=1)
  >>> check = walk_check(feet, np.full(400, 0.2), dt)
  >>> check["passes"], check["airborne_share"], check["swing_share"]
  (True, 0.0, [0.5, 0.5])
"""

from __future__ import annotations

from typing import Any

import numpy as np

UNLOADED_N = 1.0
"""A foot is unloaded below this vertical ground force in N (the Type A weighs 16.7 N)."""
BARS = {"airborne_share": 0.02, "swing_share": 0.20, "height_ratio": 0.80}
"""What a walk passes: both feet unloaded at most 2 % of the time, each foot unloaded
(swinging) at least 20 % of it, the torso above 80 % of its starting height."""


def _runs(mask: np.ndarray) -> np.ndarray:
    """Lengths of the runs of consecutive True in a 1-D boolean array."""
    edges = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def walk_check(foot_z: np.ndarray, height: np.ndarray, dt: float) -> dict[str, Any]:
    """The walk check of per-step foot forces and torso heights.

    Args:
      foot_z: (M, 2) vertical ground force on the (right, left) foot in N, every step.
      height: (M,) height of the torso point in m at the same steps; ``height[0]`` is
        the starting height.
      dt: time between steps in s.

    Returns:
      A JSON-ready dict: airborne_share, airborne_count, airborne_per_s,
      airborne_longest_s, swing_share ([right, left]), height_ratio, steps, seconds,
      passes, failed (the bars missed, by name) and shortfall (0 when it passes).
      An empty record (M = 0) fails every bar.
    """
    foot_z = np.asarray(foot_z, dtype=np.float64)
    height = np.asarray(height, dtype=np.float64)
    if foot_z.ndim != 2 or foot_z.shape[1] != 2 or height.shape != (foot_z.shape[0],):
        raise ValueError(
            f"foot_z must be (M, 2) and height (M,), got {foot_z.shape}, {height.shape}"
        )
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive time step, got {dt}")
    m = foot_z.shape[0]
    if m == 0:
        return _verdict(1.0, 0, 0.0, 0.0, [0.0, 0.0], 0.0, 0, dt)
    unloaded = ~(foot_z >= UNLOADED_N)  # NaN counts as unloaded
    both = unloaded.all(axis=1)
    runs = _runs(both)
    start = height[0]
    ratio = float(np.min(height) / start) if start > 0 and np.isfinite(height).all() else 0.0
    return _verdict(
        float(both.mean()),
        int(runs.size),
        float(runs.max() * dt) if runs.size else 0.0,
        m * dt,
        [float(s) for s in unloaded.mean(axis=0)],
        ratio,
        m,
        dt,
    )


def _verdict(
    airborne: float,
    count: int,
    longest_s: float,
    seconds: float,
    swing: list[float],
    ratio: float,
    steps: int,
    dt: float,
) -> dict[str, Any]:
    misses = {
        "airborne_share": max(0.0, airborne - BARS["airborne_share"]) / BARS["airborne_share"],
        "swing_share": sum(max(0.0, BARS["swing_share"] - s) for s in swing) / BARS["swing_share"],
        "height_ratio": max(0.0, BARS["height_ratio"] - ratio) / BARS["height_ratio"],
    }
    failed = [name for name, miss in misses.items() if miss > 0]
    return {
        "airborne_share": airborne,
        "airborne_count": count,
        "airborne_per_s": count / seconds if seconds > 0 else 0.0,
        "airborne_longest_s": longest_s,
        "swing_share": swing,
        "height_ratio": ratio,
        "steps": steps,
        "seconds": seconds,
        "dt_s": dt,
        "passes": not failed,
        "failed": failed,
        "shortfall": float(sum(misses.values())),
    }


def check_of(traj: Any, z_fall_m: float | None = None) -> dict[str, Any] | None:
    """The walk check of a rollout (a ``Trajectory``) up to its fall, or None when the
    rollout has no per-step record (the Warp backend and the Gymnasium environment
    record at the sample rate only).

    Args:
      traj: the rollout, with ``step_foot_z``, ``step_height`` and ``step_dt_s``.
      z_fall_m: fall height of the torso point: the record ends at the first step below
        it (None: the whole record).
    """
    foot_z, height = getattr(traj, "step_foot_z", None), getattr(traj, "step_height", None)
    if foot_z is None or height is None:
        return None
    end = len(height)
    if z_fall_m is not None:
        below = np.flatnonzero(np.asarray(height) < z_fall_m)
        end = int(below[0]) if below.size else end
    return walk_check(foot_z[:end], height[:end], float(traj.step_dt_s))


def describe(check: dict[str, Any] | None) -> str:
    """One line for a person: 'passes' or what failed, with the numbers."""
    if check is None:
        return "walk check: not measured (no per-step record)"
    right, left = check["swing_share"]
    verdict = "passes" if check["passes"] else "FAILS on " + ", ".join(check["failed"])
    return (
        f"walk check {verdict}: both feet off {100 * check['airborne_share']:.2f} % "
        f"({check['airborne_count']} times, longest {1000 * check['airborne_longest_s']:.1f} ms), "
        f"swing R {100 * right:.0f} % L {100 * left:.0f} %, "
        f"lowest torso {100 * check['height_ratio']:.0f} % of its start"
    )
