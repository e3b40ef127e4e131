"""FunctionGait: the base of the representations given as a function of the phase.

Polynomial, sinusoid and Fourier gaits (thesis section 3.4) compute their targets from
parameters at any phase; ``to_matrix`` samples that function (``matrix.sample``). The
matrix form itself is a ``Gait`` but no ``FunctionGait``: it resamples its own table.
"""

from __future__ import annotations

from dataclasses import dataclass

from evogait.gait.base import Gait
from evogait.gait.matrix import MatrixGait, sample


@dataclass(frozen=True, kw_only=True, eq=False)
class FunctionGait(Gait):
    """A gait whose ``values`` come from a closed-form function of the phase."""

    def to_matrix(self, num_timestamps: int) -> MatrixGait:
        """Sample the gait at phases j / num_timestamps, j = 0..num_timestamps-1.

        Args:
          num_timestamps: number of columns T (>= 1).

        Returns:
          MatrixGait with table (num_motors, T), same ids, units, period and hold.
        """
        return sample(self, num_timestamps)


__all__ = ["FunctionGait"]
