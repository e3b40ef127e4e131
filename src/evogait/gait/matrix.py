"""MatrixGait: a motors x timestamps table of targets, linearly interpolated in phase.

Thesis eq. 3.3: m[i, j] is the target of motor i at timestamp j. Timestamp j sits at
phase j / T; between timestamps the target is interpolated linearly, and the last
timestamp is interpolated back to the first, so the gait is periodic and continuous.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np

from evogait.checks import as_count
from evogait.gait.base import MAX_TIMESTAMPS, Gait, as_float_array, check_rows


@dataclass(frozen=True, kw_only=True, eq=False)
class MatrixGait(Gait):
    """Gait stored as a (num_motors, num_timestamps) table (thesis eq. 3.3).

    Example:
      >>> gait = MatrixGait(table=[[0.0, 10.0, 20.0, 30.0]], motor_ids=(9,))
      >>> gait.values([0.0, 0.125, 0.875]).tolist()  # 0.875: between j = 3 and j = 0
      [[0.0, 5.0, 15.0]]
    """

    name: ClassVar[str] = "matrix"
    param_keys: ClassVar[tuple[str, ...]] = ("table",)

    table: np.ndarray
    """(num_motors, num_timestamps) targets in ``units``; column j is at phase j / T."""

    def __post_init__(self) -> None:
        super().__post_init__()
        table = as_float_array(self.table, 2, "table")
        check_rows(table, self.num_motors, "table")
        if table.shape[1] < 1:
            raise ValueError("table needs at least one timestamp (column)")
        if table.shape[1] > MAX_TIMESTAMPS:
            raise ValueError(
                f"table has {table.shape[1]} timestamps (columns); at most {MAX_TIMESTAMPS}"
            )
        object.__setattr__(self, "table", table)

    @property
    def num_timestamps(self) -> int:
        """Number of columns T of the table."""
        return int(self.table.shape[1])

    def _values(self, s: np.ndarray) -> np.ndarray:
        num_timestamps = self.num_timestamps
        u = s * num_timestamps
        # Snap rounding noise (e.g. (j / T) * T = j - 1e-16) onto the timestamp.
        nearest = np.rint(u)
        u = np.where(np.abs(u - nearest) < 1e-9, nearest, u)
        lower = np.floor(u)
        weight = u - lower
        j0 = lower.astype(int) % num_timestamps
        j1 = (j0 + 1) % num_timestamps  # periodic: the last column blends into the first
        return self.table[:, j0] * (1.0 - weight) + self.table[:, j1] * weight

    def to_matrix(self, num_timestamps: int) -> MatrixGait:
        """Resample the table to ``num_timestamps`` columns (itself if T is unchanged).

        Args:
          num_timestamps: number of columns T (>= 1).

        Returns:
          MatrixGait with table (num_motors, T).
        """
        num_timestamps = as_count(num_timestamps, "num_timestamps", maximum=MAX_TIMESTAMPS)
        if num_timestamps == self.num_timestamps:
            return (
                self if type(self) is MatrixGait else MatrixGait(table=self.table, **self._common())
            )
        return sample(self, num_timestamps)

    @classmethod
    def from_matrix(cls, matrix: MatrixGait) -> Self:
        """Identity: the matrix is already this representation.

        Args:
          matrix: samples, table (num_motors, T).

        Returns:
          A MatrixGait with the same table and common fields.
        """
        if type(matrix) is cls:
            return matrix
        return cls(table=matrix.table, **matrix._common())

    def to_params(self) -> dict[str, Any]:
        """{"table": (num_motors, num_timestamps) nested list}."""
        return {"table": self.table.tolist()}

    @classmethod
    def _fields_from_params(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        return {"table": as_float_array(params["table"], 2, "params.table")}


def sample(gait: Gait, num_timestamps: int) -> MatrixGait:
    """Sample any gait at phases j / num_timestamps, j = 0..num_timestamps-1.

    Args:
      gait: the gait to sample.
      num_timestamps: number of columns T (>= 1).

    Returns:
      MatrixGait with table (num_motors, T), same ids, units, period and hold.
    """
    num_timestamps = as_count(num_timestamps, "num_timestamps", maximum=MAX_TIMESTAMPS)
    table = gait.values(np.arange(num_timestamps) / num_timestamps)
    return MatrixGait(table=table, **gait._common())
