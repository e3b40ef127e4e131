"""The time base as a gene: a gait's period (seconds per cycle) searched with its shape.

Every genome's genes lie in the AX-12's tick range [0, 1023] (``tick_genome.TICK_LO``,
``TICK_HI``), so that the strategies' step sizes (the GA's ``mutation_sigma`` in ticks,
CMA-ES's ``sigma0`` as a fraction of the range) mean the same share of a gene's range in
every representation. The period gene g maps log-uniformly onto [min_s, max_s]:
period = min_s * (max_s / min_s) ** (g / 1023), so a step of the gene changes the tempo
by the same factor anywhere in the range.

What the servos can follow bounds the period from below: a gait whose joints would have
to turn faster than the servo's top speed (its no-load speed at the supply voltage, or
the moving-speed register's cap when one is set) is played at the shortest period at
which its fastest joint just keeps up (``followable_period_s``). Decoding clamps to it,
so no evolved gait asks the servos for more than they can do, and the period a gait
file records is the one played.

Example:
  >>> tb = TimeBase(min_s=0.5, max_s=8.0, speed_rad_s=5.0)
  >>> round(tb.period_of(0.0), 6), round(tb.period_of(1023.0), 6), round(tb.period_of(511.5), 6)
  (0.5, 8.0, 2.0)
  >>> float(tb.gene_of(2.0)).__round__(6)
  511.5
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evogait import units
from evogait.gait import Gait
from evogait.gait.base import MAX_PERIOD_S

GENE_LO, GENE_HI = 0.0, float(units.TICKS_MAX)
"""Bounds of every gene: the tick range, whatever the gene means."""
SPEED_SAMPLES = 256
"""Phases at which a gait's joint speed is sampled to find its fastest joint."""


@dataclass(frozen=True)
class TimeBase:
    """The period gene's range and the servo speed that bounds it from below."""

    min_s: float
    """Shortest period the gene can ask for, in s."""
    max_s: float
    """Longest period, in s."""
    speed_rad_s: float
    """Top joint speed the servos can follow in rad/s (``servo_speed_rad_s``)."""

    def __post_init__(self) -> None:
        if not 0 < self.min_s < self.max_s:
            raise ValueError(f"need 0 < min_s < max_s, got {self.min_s}, {self.max_s}")
        if not self.speed_rad_s > 0:
            raise ValueError(f"speed_rad_s must be positive, got {self.speed_rad_s}")

    def period_of(self, gene: float) -> float:
        """Period in s of a gene value (clipped to the gene range)."""
        u = float(np.clip(gene, GENE_LO, GENE_HI)) / GENE_HI
        return float(self.min_s * (self.max_s / self.min_s) ** u)

    def gene_of(self, period_s: float) -> float:
        """Gene value of a period (clipped to [min_s, max_s])."""
        p = float(np.clip(period_s, self.min_s, self.max_s))
        return float(GENE_HI * np.log(p / self.min_s) / np.log(self.max_s / self.min_s))

    def played(self, gait: Gait, period_s: float) -> Gait:
        """``gait`` at ``period_s``, or at the shortest period its joints can follow (which
        may exceed ``max_s``: the servo's limit wins over the gene's range)."""
        period = max(period_s, followable_period_s(gait, self.speed_rad_s))
        return gait.with_period(min(period, MAX_PERIOD_S))


def followable_period_s(gait: Gait, speed_rad_s: float) -> float:
    """Shortest period at which no driven joint of ``gait`` turns faster than ``speed_rad_s``.

    The gait's fastest joint moves max |d angle / d phase| rad per cycle (sampled at
    ``SPEED_SAMPLES`` phases, wrap-around included); at period T it turns that / T rad/s.

    Returns:
      That maximum over ``speed_rad_s``, in s (0 for a gait that stands still).
    """
    s = np.arange(SPEED_SAMPLES + 1) / SPEED_SAMPLES
    ids = np.array(gait.motor_ids)
    rad = units.to_rad(gait.values(s).T, gait.units, ids, robot=gait.spec)  # (S+1, M)
    per_cycle = np.abs(np.diff(rad, axis=0)).max() * SPEED_SAMPLES
    return float(per_cycle / speed_rad_s)


def servo_speed_rad_s(servo) -> float:
    """Top speed of a ``ServoParams``: its no-load speed at the supply, or the lower cap
    of its moving-speed register."""
    return float(min(servo.no_load_speed_at_supply_rad_s, servo.speed_limit_rad_s))


__all__ = ["GENE_HI", "GENE_LO", "TimeBase", "followable_period_s", "servo_speed_rad_s"]
