"""One score of a rollout: metrics, cycle continuity and fitness, computed one way.

Evaluation, ``evogait simulate``, reports and videos all score a gait here, so they give
the same numbers for the same gait. Cycle continuity is measured on the gait sampled at
``num_timestamps`` columns, the genome's own resolution (``search.num_timestamps``,
the thesis' 40): for an evolved gait that is its genome matrix itself.

Example:
  >>> from evogait.gait import original_gait
  >>> from evogait.sim.scenario import Scenario
  >>> from evogait.sim.rollout import Simulates
  >>> with Simulator(1) as sim:
  ...     (scored,) = simulate_and_score(sim, [original_gait()], Scenario(num_cycles=1))
  >>> sorted(scored.metrics)[:3]
  ['abs_m', 'cycle_continuity_rad', 'cycles']
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from evogait import units
from evogait.fitness import FitnessConfig, fitness_of
from evogait.gait import Gait
from evogait.metrics import compute_metrics, cycle_continuity, play_time, speed_m_s
from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.sim.rollout import Simulates
from evogait.sim.scenario import Scenario
from evogait.sim.trajectory import Trajectory
from evogait.walkcheck import check_of

CONTINUITY_TIMESTAMPS = 40
"""Default sampling of a gait for its cycle continuity: the thesis' genome columns."""


def gait_continuity(gait: Gait, num_timestamps: int = CONTINUITY_TIMESTAMPS) -> float:
    """Cycle continuity (``metrics.cycle_continuity``) of a gait in rad.

    Args:
      gait: any representation; sampled at phases j / num_timestamps.
      num_timestamps: columns to sample (a matrix gait of that width is used as it is).

    Returns:
      Mean wrap-around jump over the gait's motors in rad.
    """
    table = gait.to_matrix(num_timestamps).table
    ids = np.array(gait.motor_ids)
    return cycle_continuity(units.to_rad(table.T, gait.units, ids).T)


def score(
    traj: Trajectory,
    gait: Gait,
    z_fall_m: float,
    penalty_m: float,
    weights: FitnessConfig,
    num_timestamps: int = CONTINUITY_TIMESTAMPS,
) -> dict:
    """Metrics, continuity and fitness of one rollout of ``gait``.

    Args:
      traj: the rollout.
      gait: the gait it played.
      z_fall_m, penalty_m: ``robot.pose.fall_limits`` of the model it ran on.
      weights: fitness weights.
      num_timestamps: sampling of the gait for its cycle continuity.

    Returns:
      ``compute_metrics`` plus 'cycle_continuity_rad', 'fitness' (None when not finite)
      and 'sim_steps' (physics steps actually simulated). A timed rollout
      (``Scenario.duration_s``) or the 'speed' fitness adds 'speed_m_s'
      (``metrics.speed_m_s``) and 'play_s' (``metrics.play_time``), a walk weight
      'walk' (``walkcheck.check_of``); the cycle-based default keeps its keys as they
      were.
    """
    m = compute_metrics(traj, z_fall_m, penalty_m)
    if traj.extra.get("timed") or weights.distance == "speed":
        m["speed_m_s"] = speed_m_s(m)
        m["play_s"] = play_time(traj)
    m["cycle_continuity_rad"] = gait_continuity(gait, num_timestamps)
    if weights.walk:
        m["walk"] = check_of(traj, z_fall_m)
        if m["walk"] is None:
            raise ValueError(
                "[fitness] walk needs the walk check's per-step record, which this "
                "backend does not keep (use threads, processes or ray)"
            )
    f = fitness_of(m, m["cycle_continuity_rad"], weights)
    m["fitness"] = f if np.isfinite(f) else None
    m["sim_steps"] = int(traj.extra.get("sim_steps", 0))
    return m


@dataclass(frozen=True)
class Scored:
    """A gait's rollout with its score."""

    traj: Trajectory
    metrics: dict
    """``score`` of the rollout."""
    fitness: float
    """Fitness as a float (-inf for a failed rollout)."""
    z_fall_m: float
    """Fall height of P on this robot in m."""


def simulate_and_score(
    sim: Simulates,
    gaits: Sequence[Gait],
    scenario: Scenario,
    weights: FitnessConfig | None = None,
    num_timestamps: int = CONTINUITY_TIMESTAMPS,
) -> list[Scored]:
    """Simulate gaits on one scenario and score each rollout.

    Args:
      sim: the simulator (its thread count never changes a result).
      gaits: the batch.
      scenario: robot and recording settings, shared by the batch.
      weights: fitness weights (None: the defaults).
      num_timestamps: sampling of each gait for its cycle continuity.

    Returns:
      One Scored per gait, in order.
    """
    return score_batch(sim.run(list(gaits), scenario), gaits, scenario, weights, num_timestamps)


def score_batch(
    trajs: Sequence[Trajectory],
    gaits: Sequence[Gait],
    scenario: Scenario,
    weights: FitnessConfig | None = None,
    num_timestamps: int = CONTINUITY_TIMESTAMPS,
) -> list[Scored]:
    """Score rollouts of ``gaits`` on ``scenario`` (``simulate_and_score`` after the run)."""
    weights = weights or FitnessConfig()
    z_fall, penalty = pose.fall_limits(build_model(scenario.robot))
    out = []
    for gait, traj in zip(gaits, trajs, strict=True):
        m = score(traj, gait, z_fall, penalty, weights, num_timestamps)
        fit = float("-inf") if m["fitness"] is None else float(m["fitness"])
        out.append(Scored(traj, m, fit, z_fall))
    return out
