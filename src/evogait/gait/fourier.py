"""FourierGait: a truncated Fourier series per motor in the cycle phase.

f_i(s) = d_i + sum_{k=1..K} (a_ik cos(2 pi k s) + b_ik sin(2 pi k s)). Gaits are
commonly described by Fourier series (thesis section 3.4.2 and its reference [7]); with
K = 1 this is the sinusoid of eq. 3.2 with b = 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np

from evogait.checks import as_count
from evogait.gait.base import MAX_HARMONICS, as_float_array, check_rows
from evogait.gait.function import FunctionGait
from evogait.gait.matrix import MatrixGait


@dataclass(frozen=True, kw_only=True, eq=False)
class FourierGait(FunctionGait):
    """Per-motor Fourier series of K harmonics.

    Example:
      >>> gait = FourierGait(d=[500.0], a=[[10.0, 0.0]], b=[[0.0, 4.0]], motor_ids=(9,))
      >>> gait.values([0.125]).round(6).tolist()  # 500 + 10 cos(pi/4) + 4 sin(pi/2)
      [[511.071068]]
    """

    name: ClassVar[str] = "fourier"
    param_keys: ClassVar[tuple[str, ...]] = ("d", "a", "b")

    d: np.ndarray
    """(num_motors,) mean value in ``units``."""
    a: np.ndarray
    """(num_motors, K) cosine coefficients in ``units``, harmonic k = 1..K."""
    b: np.ndarray
    """(num_motors, K) sine coefficients in ``units``, harmonic k = 1..K."""

    def __post_init__(self) -> None:
        super().__post_init__()
        d = as_float_array(self.d, 1, "d")
        check_rows(d, self.num_motors, "d")
        a = _as_harmonics(self.a, self.num_motors, "a")
        b = _as_harmonics(self.b, self.num_motors, "b")
        if a.shape != b.shape:
            raise ValueError(f"a {a.shape} and b {b.shape} must have the same shape")
        object.__setattr__(self, "d", d)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)

    @property
    def num_harmonics(self) -> int:
        """Number of harmonics K."""
        return int(self.a.shape[1])

    def _values(self, s: np.ndarray) -> np.ndarray:
        k = np.arange(1, self.num_harmonics + 1)
        angle = 2.0 * np.pi * k[:, None] * s[None, :]  # (K, num_phases)
        return self.d[:, None] + self.a @ np.cos(angle) + self.b @ np.sin(angle)

    @classmethod
    def from_matrix(cls, matrix: MatrixGait, *, num_harmonics: int = 6) -> Self:
        """Least-squares fit of K harmonics to each row of the matrix.

        Exact (to rounding) when the rows are trigonometric polynomials of degree
        <= K and K <= (T - 1) // 2.

        Args:
          matrix: samples, table (num_motors, T) at phases j / T.
          num_harmonics: K >= 0; needs T >= 2 K + 1.

        Returns:
          FourierGait with (num_motors, K) coefficients.
        """
        num_harmonics = as_count(num_harmonics, "num_harmonics", minimum=0, maximum=MAX_HARMONICS)
        num_timestamps = matrix.num_timestamps
        if num_timestamps < 2 * num_harmonics + 1:
            raise ValueError(
                f"{num_timestamps} timestamps cannot determine {num_harmonics} "
                f"harmonics; need at least {2 * num_harmonics + 1}"
            )
        s = np.arange(num_timestamps) / num_timestamps
        angle = 2.0 * np.pi * np.outer(s, np.arange(1, num_harmonics + 1))
        design = np.hstack([np.ones((num_timestamps, 1)), np.cos(angle), np.sin(angle)])
        coef, *_ = np.linalg.lstsq(design, matrix.table.T, rcond=None)
        coef = coef.T  # (num_motors, 1 + 2 K)
        return cls(
            d=coef[:, 0],
            a=coef[:, 1 : 1 + num_harmonics],
            b=coef[:, 1 + num_harmonics :],
            **matrix._common(),
        )

    def to_params(self) -> dict[str, Any]:
        """{"d": (num_motors,), "a", "b": (num_motors, K) nested lists}."""
        return {"d": self.d.tolist(), "a": self.a.tolist(), "b": self.b.tolist()}

    @classmethod
    def _fields_from_params(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        return {
            "d": as_float_array(params["d"], 1, "params.d"),
            "a": as_float_array(params["a"], 2, "params.a"),
            "b": as_float_array(params["b"], 2, "params.b"),
        }


def _as_harmonics(value: Any, num_motors: int, what: str) -> np.ndarray:
    array = as_float_array(value, 2, what)
    check_rows(array, num_motors, what)
    if array.shape[1] > MAX_HARMONICS:
        raise ValueError(f"{what} has {array.shape[1]} harmonics; at most {MAX_HARMONICS}")
    return array
