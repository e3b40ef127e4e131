"""Fitness of one rollout: the thesis' distance criterion minus weighted penalties (eq. 4.1-4.4)."""

from __future__ import annotations

import numpy as np

from evogait.evolve.config import FitnessConfig


def fitness_of(metrics: dict, continuity_rad: float, w: FitnessConfig) -> float:
    """Weighted fitness (maximised). A numerically unstable rollout gets -inf.

    F = D - w_fall * fall_penalty - w_abs * ABS - w_zmp * zmp_error - w_energy * energy
        - w_cont * cycle_continuity, with D = dx - |dy| (eq. 4.1) or the distance (2.4).

    Args:
      metrics: ``evogait.metrics.compute_metrics`` of the rollout.
      continuity_rad: the gait's cycle continuity in rad.
      w: the weights.

    Returns:
      Fitness in m-equivalents; -inf for unstable physics or a non-finite result.
    """
    if metrics["unstable"]:
        return float("-inf")
    d = metrics["straightness_m"] if w.distance == "straightness" else metrics["distance_m"]
    f = d - w.fall * metrics["fall_penalty_m"] - w.abs * metrics["abs_m"]
    f -= w.zmp_error * (metrics["zmp_error_m"] or 0.0)
    f -= w.energy * metrics["energy_j"] + w.cycle_continuity * continuity_rad
    return float(f) if np.isfinite(f) else float("-inf")
