"""SinusoidGait: one sine wave per motor, a sin(b x + c) + d (thesis eq. 3.2).

The thesis prints eq. 3.2 as "a + sin(bx + c) + d"; the amplitude form a sin(bx + c) + d
is meant (its figure 3.5 fits amplitudes). Here x = 2 pi s for the cycle phase s, so
b = 1 is one oscillation per cycle. Integer b keeps the gait periodic; a non-integer b
is accepted but then the gait jumps when the cycle restarts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np

from evogait.gait.base import MAX_HARMONICS, as_float_array, check_rows
from evogait.gait.function import FunctionGait
from evogait.gait.matrix import MatrixGait


@dataclass(frozen=True, kw_only=True, eq=False)
class SinusoidGait(FunctionGait):
    """Per-motor a sin(b 2 pi s + c) + d (thesis eq. 3.2).

    Example:
      >>> gait = SinusoidGait(a=[10.0], b=[1], c=[0.0], d=[512.0], motor_ids=(9,))
      >>> gait.values([0.0, 0.25, 0.75]).tolist()
      [[512.0, 522.0, 502.0]]
    """

    name: ClassVar[str] = "sinusoid"
    param_keys: ClassVar[tuple[str, ...]] = ("a", "b", "c", "d")

    a: np.ndarray
    """(num_motors,) amplitude in ``units``."""
    b: np.ndarray
    """(num_motors,) oscillations per cycle (> 0; integer keeps the gait periodic)."""
    c: np.ndarray
    """(num_motors,) phase offset in rad."""
    d: np.ndarray
    """(num_motors,) mean value in ``units``."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for key in self.param_keys:
            array = as_float_array(getattr(self, key), 1, key)
            check_rows(array, self.num_motors, key)
            object.__setattr__(self, key, array)
        if not np.all((self.b > 0) & (self.b <= MAX_HARMONICS)):
            bad = float(self.b[~((self.b > 0) & (self.b <= MAX_HARMONICS))][0])
            raise ValueError(
                f"b must be positive and at most {MAX_HARMONICS} oscillations per cycle, "
                f"got {bad:.6g}"
            )

    def _values(self, s: np.ndarray) -> np.ndarray:
        x = 2.0 * np.pi * s
        angle = self.b[:, None] * x[None, :] + self.c[:, None]
        return self.a[:, None] * np.sin(angle) + self.d[:, None]

    @classmethod
    def from_matrix(
        cls, matrix: MatrixGait, *, b: float | Sequence[float] | np.ndarray = 1
    ) -> Self:
        """Linear least-squares fit of a, c, d for given frequencies b.

        a sin(b x + c) = p sin(b x) + q cos(b x) with p = a cos c, q = a sin c, so
        [sin, cos, 1] columns give p, q, d; then a = hypot(p, q) >= 0, c = atan2(q, p).

        Args:
          matrix: samples, table (num_motors, T) at phases j / T.
          b: oscillations per cycle, one for all motors or one per motor; T must
            exceed 2 b (Nyquist) for the fit to be determined.

        Returns:
          SinusoidGait with a >= 0 and c in [-pi, pi].
        """
        b_arr = np.asarray(b, dtype=float)
        if b_arr.ndim == 0:
            b_arr = np.full(matrix.num_motors, float(b_arr))
        if b_arr.shape != (matrix.num_motors,):
            raise ValueError(
                f"b has shape {b_arr.shape}; expected one value or "
                f"{matrix.num_motors} (one per motor)"
            )
        if not np.all(b_arr > 0):
            raise ValueError(f"b must be positive, got {b_arr.tolist()}")
        num_timestamps = matrix.num_timestamps
        if num_timestamps <= 2 * np.max(b_arr):
            raise ValueError(
                f"{num_timestamps} timestamps cannot resolve b = {np.max(b_arr)}; "
                "need more than 2 b timestamps"
            )
        x = 2.0 * np.pi * np.arange(num_timestamps) / num_timestamps
        a, c, d = (np.empty(matrix.num_motors) for _ in range(3))
        for i, (freq, y) in enumerate(zip(b_arr, matrix.table, strict=True)):
            design = np.column_stack([np.sin(freq * x), np.cos(freq * x), np.ones_like(x)])
            (p, q, d[i]), *_ = np.linalg.lstsq(design, y, rcond=None)
            a[i], c[i] = np.hypot(p, q), np.arctan2(q, p)
        return cls(a=a, b=b_arr, c=c, d=d, **matrix._common())

    def to_params(self) -> dict[str, Any]:
        """{"a", "b", "c", "d"}: (num_motors,) lists."""
        return {key: getattr(self, key).tolist() for key in self.param_keys}

    @classmethod
    def _fields_from_params(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        return {key: as_float_array(params[key], 1, f"params.{key}") for key in cls.param_keys}
