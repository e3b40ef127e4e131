"""PolynomialGait: one polynomial of order <= 14 per motor (thesis eq. 3.1).

f_i(x) = c_i,n x^n + ... + c_i,1 x + c_i,0, coefficients listed highest power first as
in the thesis and the original Java source. The phase s in [0, 1) maps to
x = x0 + s (x1 - x0) with ``domain = (x0, x1)``; the original gait uses (1.0, 14.7).
A polynomial gait is not periodic in general: like the Java loop it jumps from the
value at x1 back to the value at x0 when a cycle restarts.

Fitting a high order in raw x is ill-conditioned, so ``from_matrix`` fits a Chebyshev
series in the scaled variable t = 2 s - 1 in [-1, 1] and stores the power-basis
coefficients in t (``basis="scaled"``), or, on request, converts them to the thesis
power basis in x (``basis="x"``), which is checked and refused where the conversion
loses precision (domains far from x = 0). Measured for the original gait's orders
(6..14), 274 samples: fit + re-evaluation reproduces the samples to 2e-5 ticks in
either basis on domain (1, 14.7); on domain (10, 20) the x basis loses ~2 ticks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np
from numpy.polynomial import chebyshev
from numpy.polynomial import polynomial as power

from evogait.checks import as_count, as_number
from evogait.gait.base import as_float_array, check_rows
from evogait.gait.function import FunctionGait
from evogait.gait.matrix import MatrixGait

MAX_ORDER = 14
BASES = ("x", "scaled")
# Largest conversion error accepted by basis="x", relative to 1 + max |value|.
CONVERSION_RTOL = 1e-6


@dataclass(frozen=True, kw_only=True, eq=False)
class PolynomialGait(FunctionGait):
    """Per-motor polynomials in the phase variable (thesis eq. 3.1).

    Example:
      >>> gait = PolynomialGait(coefficients=[[2.0, -1.0, 500.0]], motor_ids=(9,),
      ...                       domain=(1.0, 3.0))
      >>> gait.values([0.5]).tolist()  # x = 2: 2*4 - 2 + 500
      [[506.0]]
    """

    name: ClassVar[str] = "polynomial"
    param_keys: ClassVar[tuple[str, ...]] = ("coefficients", "domain", "basis")

    coefficients: tuple[np.ndarray, ...]
    """Per motor (order + 1,) coefficients, highest power first; orders may differ."""
    domain: tuple[float, float] = (0.0, 1.0)
    """(x0, x1): x at phase 0 and at phase 1 (x1 > x0)."""
    basis: str = "x"
    """"x": power basis in x (thesis form); "scaled": power basis in t = 2 s - 1."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.coefficients, np.ndarray) and self.coefficients.ndim == 2:
            rows: Sequence[Any] = list(self.coefficients)
        elif isinstance(self.coefficients, list | tuple):
            rows = self.coefficients
        else:
            raise ValueError("coefficients must be a list with one list per motor")
        check_rows(rows, self.num_motors, "coefficients")
        coefficients = []
        for motor_id, row in zip(self.motor_ids, rows, strict=True):
            coef = as_float_array(row, 1, f"coefficients of motor {motor_id}")
            if not 1 <= len(coef) <= MAX_ORDER + 1:
                raise ValueError(
                    f"polynomial of motor {motor_id} has order {len(coef) - 1}; "
                    f"orders must be 0..{MAX_ORDER}"
                )
            coefficients.append(coef)
        domain = _as_domain(self.domain)
        if self.basis not in BASES:
            raise ValueError(f"unknown basis {self.basis!r}; expected 'x' or 'scaled'")
        object.__setattr__(self, "coefficients", tuple(coefficients))
        object.__setattr__(self, "domain", domain)

    @property
    def orders(self) -> tuple[int, ...]:
        """Polynomial order of each motor."""
        return tuple(len(c) - 1 for c in self.coefficients)

    def variable(self, s: np.ndarray) -> np.ndarray:
        """The polynomial variable at phases s: x (basis "x") or t = 2 s - 1."""
        if self.basis == "scaled":
            return 2.0 * s - 1.0
        x0, x1 = self.domain
        return x0 + s * (x1 - x0)

    def _values(self, s: np.ndarray) -> np.ndarray:
        x = self.variable(s)
        # np.polyval is Horner's scheme, highest power first, as the Java evaluated it.
        return np.stack([np.polyval(c, x) for c in self.coefficients])

    def with_basis(self, basis: str) -> PolynomialGait:
        """The same polynomials re-expressed in another basis ("x" or "scaled").

        Args:
          basis: target basis.

        Returns:
          PolynomialGait with converted coefficients (exact up to rounding, which
          grows with order and with |x0|, |x1|).
        """
        if basis not in BASES:
            raise ValueError(f"unknown basis {basis!r}; expected 'x' or 'scaled'")
        if basis == self.basis:
            return self
        convert = _scaled_to_x if basis == "x" else _x_to_scaled
        coefficients = tuple(convert(c, self.domain) for c in self.coefficients)
        return PolynomialGait(
            coefficients=coefficients, domain=self.domain, basis=basis, **self._common()
        )

    @classmethod
    def from_matrix(
        cls,
        matrix: MatrixGait,
        *,
        orders: int | Sequence[int] = 6,
        domain: tuple[float, float] = (0.0, 1.0),
        basis: str = "scaled",
    ) -> Self:
        """Least-squares polynomial fit to each row of the matrix.

        Args:
          matrix: samples, table (num_motors, T) at phases j / T.
          orders: polynomial order (<= 14), one for all motors or one per motor;
            T must exceed each order.
          domain: (x0, x1) of the phase variable x.
          basis: "scaled" (well conditioned, default) or "x" (thesis form; raises
            ValueError if converting the fit to powers of x loses precision).

        Returns:
          PolynomialGait with the matrix's ids, units, period and hold.
        """
        if basis not in BASES:
            raise ValueError(f"unknown basis {basis!r}; expected 'x' or 'scaled'")
        domain = _as_domain(domain)
        order_list = _as_orders(orders, matrix.num_motors)
        t = 2.0 * np.arange(matrix.num_timestamps) / matrix.num_timestamps - 1.0
        coefficients = []
        for motor_id, order, y in zip(matrix.motor_ids, order_list, matrix.table, strict=True):
            if matrix.num_timestamps <= order:
                raise ValueError(
                    f"cannot fit order {order} to {matrix.num_timestamps} timestamps "
                    f"(motor {motor_id}); need more timestamps than the order"
                )
            # Chebyshev series in t is well conditioned; then power basis in t.
            coef_t = chebyshev.cheb2poly(chebyshev.chebfit(t, y, order))[::-1]
            coef_t = np.pad(coef_t, (order + 1 - len(coef_t), 0))
            if basis == "x":
                coef = _scaled_to_x(coef_t, domain)
                x = domain[0] + (t + 1.0) / 2.0 * (domain[1] - domain[0])
                error = np.max(np.abs(np.polyval(coef, x) - np.polyval(coef_t, t)))
                limit = CONVERSION_RTOL * (1.0 + np.max(np.abs(y)))
                if error > limit:
                    raise ValueError(
                        f"converting the order-{order} fit of motor {motor_id} to "
                        f"powers of x on domain {domain} loses {error:.3g} (> "
                        f"{limit:.3g}); use basis='scaled' or a domain nearer x = 0"
                    )
                coef_t = coef
            coefficients.append(coef_t)
        return cls(
            coefficients=tuple(coefficients),
            domain=domain,
            basis=basis,
            **matrix._common(),
        )

    def to_params(self) -> dict[str, Any]:
        """{"coefficients": per-motor lists, highest power first; "domain"; "basis"}."""
        return {
            "coefficients": [c.tolist() for c in self.coefficients],
            "domain": list(self.domain),
            "basis": self.basis,
        }

    @classmethod
    def _fields_from_params(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        rows = params["coefficients"]
        if not isinstance(rows, list | tuple):
            raise ValueError("params.coefficients must be a list of per-motor lists")
        domain = params["domain"]
        if not isinstance(domain, list | tuple):
            raise ValueError("params.domain must be a list [x0, x1]")
        basis = params["basis"]
        if not isinstance(basis, str):
            raise ValueError("params.basis must be a string ('x' or 'scaled')")
        return {
            "coefficients": tuple(
                as_float_array(row, 1, f"params.coefficients[{i}]") for i, row in enumerate(rows)
            ),
            "domain": tuple(domain),
            "basis": basis,
        }


def _as_domain(domain: Any) -> tuple[float, float]:
    if not isinstance(domain, list | tuple | np.ndarray) or len(domain) != 2:
        raise ValueError(f"domain must be a pair (x0, x1), got {domain!r}")
    x0, x1 = (as_number(v, "domain") for v in domain)
    if not x1 > x0:
        raise ValueError(f"domain must have x1 > x0, got ({x0}, {x1})")
    return (x0, x1)


def _as_orders(orders: int | Sequence[int], num_motors: int) -> list[int]:
    if isinstance(orders, list | tuple | np.ndarray):
        order_list = [as_count(o, "orders", minimum=0) for o in orders]
        if len(order_list) != num_motors:
            raise ValueError(f"orders has {len(order_list)} entries for {num_motors} motors")
    else:
        order_list = [as_count(orders, "orders", minimum=0)] * num_motors
    for order in order_list:
        if order > MAX_ORDER:
            raise ValueError(f"polynomial order {order} exceeds {MAX_ORDER}")
    return order_list


def _substitute(coef: np.ndarray, slope: float, offset: float) -> np.ndarray:
    """Coefficients (highest first) of p(slope * v + offset) as a polynomial in v."""
    result = np.zeros(1)
    for c in coef:  # Horner on polynomial objects: result = result * (a v + b) + c
        result = power.polyadd(power.polymul(result, [offset, slope]), [c])
    result = np.asarray(result)[::-1]
    return np.pad(result, (len(coef) - len(result), 0))


def _scaled_to_x(coef_t: np.ndarray, domain: tuple[float, float]) -> np.ndarray:
    x0, x1 = domain
    # t = 2 (x - x0) / (x1 - x0) - 1
    return _substitute(coef_t, 2.0 / (x1 - x0), -2.0 * x0 / (x1 - x0) - 1.0)


def _x_to_scaled(coef_x: np.ndarray, domain: tuple[float, float]) -> np.ndarray:
    x0, x1 = domain
    # x = x0 + (t + 1) (x1 - x0) / 2
    return _substitute(coef_x, (x1 - x0) / 2.0, x0 + (x1 - x0) / 2.0)
