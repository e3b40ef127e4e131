"""Fitness of one rollout: the thesis' distance criterion minus weighted penalties (eq. 4.1-4.4).

``FitnessConfig`` (the weights) lives here, with the function that uses it, so that
evaluation and re-simulation need nothing from the search side (``evogait.evolve``).
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from evogait.section import Section

MAX_WEIGHT = 1e6
"""Fitness weights: far past any useful ratio, and weighted sums stay finite."""
DISTANCES = ("straightness", "euclidean", "speed")
"""Distance criteria D: 'straightness' = dx - |dy| (eq. 4.1); 'euclidean' (eq. 2.4);
'speed' = fitness per unit time: (dx - |dy|) / T in m/s, T the gait time the rollout was
to play (``[simulation] duration_s``, else cycles x period; see ``fitness_of``)."""

DIRECTIONS = ("forward", "backward", "left", "right")
"""Directions of travel the straightness D can reward (a steering gait's)."""

Weight = Annotated[float, Field(ge=0, le=MAX_WEIGHT)]


class FitnessConfig(Section):
    """``[fitness]``: straightness (eq. 4.1) - fall penalty (4.2) - weighted penalties (4.4)."""

    distance: Literal[DISTANCES] = "straightness"  # type: ignore[valid-type]
    """'straightness' = dx - |dy| (eq. 4.1); 'euclidean' = eq. 2.4; 'speed' = the
    straightness per second of play time, with the accumulated terms per second too."""
    fall: Weight = 1.0
    """Weight of the fall penalty (eq. 4.2)."""
    abs: Weight = 0.0
    """Weight of the accumulative backwards sway (eq. 4.3/4.4: 1 = F - ABS)."""
    zmp_error: Weight = 0.0
    """Weight of the RMS ZMP error in m."""
    energy: Weight = 0.0
    """Weight of the servos' mechanical work in J."""
    cycle_continuity: Weight = 0.0
    """Weight of the wrap-around jump of the gait in rad."""
    heading: Weight = 0.0
    """Weight of the absolute heading change in degrees (how far the walk turned)."""
    walk: Weight = 0.0
    """Weight of the walk check's shortfall (``evogait.walkcheck``: 0 when both feet are
    unloaded at most 2 % of the time, each swings at least 20 % and the torso stays above
    80 % of its height; 1.0 for, e.g., both feet off 4 % of the time), in fitness units
    (m/s with the 'speed' distance, else m) per unit shortfall. Needs the CPU backends'
    per-step record."""
    direction: Literal[DIRECTIONS] = "forward"  # type: ignore[valid-type]
    """Which way the straightness counts (along the start heading): 'forward' dx - |dy|
    (eq. 4.1), 'backward' -dx - |dy|, 'left' dy - |dx|, 'right' -dy - |dx|."""


def _straightness(metrics: dict, w: FitnessConfig) -> float:
    """Progress in ``w.direction`` less the drift across it, in m."""
    if w.direction == "forward":  # eq. 4.1 as the metrics computed it, bit for bit
        return metrics["straightness_m"]
    dx, dy = metrics["dx_m"], metrics["dy_m"]
    if dx is None or dy is None:
        return float("nan")
    along, across = {"backward": (-dx, dy), "left": (dy, dx), "right": (-dy, dx)}[w.direction]
    return along - abs(across)


def fitness_of(metrics: dict, continuity_rad: float, w: FitnessConfig) -> float:
    """Weighted fitness (maximised). A numerically unstable rollout gets -inf.

    F = D - w_fall * fall_penalty - w_abs * ABS - w_zmp * zmp_error - w_energy * energy
        - w_cont * cycle_continuity - w_heading * |heading change in deg|
        - w_walk * walk check shortfall, with
        D = dx - |dy| (eq. 4.1; along ``w.direction``, e.g. -dx - |dy| backward) or the
        distance (2.4).

    With ``w.distance == 'speed'`` every accumulated term is divided by the play time T
    (``metrics['play_s']``: ``[simulation] duration_s``, else cycles x period):
    F = (dx - |dy| - w_fall * fall_penalty - w_abs * ABS - w_energy * energy) / T
        - w_zmp * zmp_error - w_cont * cycle_continuity,
    in m/s (energy / T: mean mechanical power in W); ZMP error, continuity, heading
    change and the walk check's shortfall are not accumulated over time and stay as
    they are. T is the time the gait
    was to play, not the time to its fall: a gait that lunges and falls at once covers
    its few cm in the whole T, so falling never buys speed, and the fall penalty costs
    penalty_m / T.

    Args:
      metrics: ``evogait.metrics.compute_metrics`` of the rollout (with 'play_s' for
        'speed', and 'walk', the walk check, for a walk weight, which ``score.score``
        adds).
      continuity_rad: the gait's cycle continuity in rad.
      w: the weights.

    Returns:
      Fitness in m-equivalents; -inf for unstable physics or a non-finite result.
    """
    if metrics["unstable"]:
        return float("-inf")
    d = metrics["distance_m"] if w.distance == "euclidean" else _straightness(metrics, w)
    f = d - w.fall * metrics["fall_penalty_m"] - w.abs * metrics["abs_m"]
    f -= w.energy * metrics["energy_j"]
    if w.distance == "speed":
        f /= metrics["play_s"]
    f -= w.zmp_error * (metrics["zmp_error_m"] or 0.0)
    f -= w.cycle_continuity * continuity_rad
    if w.heading:  # (a weight of 0 leaves the thesis' fitness bit for bit as it was)
        f -= w.heading * abs(metrics["heading_change_deg"] or 0.0)
    if w.walk:  # (likewise)
        f -= w.walk * metrics["walk"]["shortfall"]
    return float(f) if np.isfinite(f) else float("-inf")
