"""The objectives NSGA-II can trade off, read from an individual's metrics.

Each objective has a fixed direction: 'maximise' or 'minimise'. ``values`` gives the
natural value (what a person reads: metres, degrees, joules), ``minimised`` the form the
sorting uses (maximised objectives negated) with ``WORST`` wherever a value is missing
or the individual is not usable (non-finite fitness or unstable physics): such an
individual is worse than any real gait in every objective at once.

Example:
  >>> m = {"dx_m": 0.4, "heading_change_deg": -12.0, "energy_j": 3.0, "unstable": False}
  >>> values(["dx", "heading", "energy"], [m], [0.3]).tolist()
  [[0.4, 12.0, 3.0]]
  >>> minimised(["dx", "heading"], values(["dx", "heading"], [m], [0.3])).tolist()
  [[-0.4, 12.0]]
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from evogait.metrics import speed_m_s

WORST = 1e12
"""Minimised value of a missing objective or an unusable individual (finite, so crowding
distances stay numbers): worse than any gait's metres, degrees or joules."""


def _get(metrics: dict, key: str) -> float | None:
    value = metrics.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def _speed(m: dict, fitness: float) -> float | None:
    if "speed_m_s" in m:
        return _get(m, "speed_m_s")
    try:
        return speed_m_s(m)  # dx over the walked time (up to a fall)
    except (KeyError, TypeError, ZeroDivisionError):
        return None


def _abs_of(key: str) -> Callable[[dict, float], float | None]:
    def fn(m: dict, fitness: float) -> float | None:
        v = _get(m, key)
        return None if v is None else abs(v)

    return fn


def _key(key: str) -> Callable[[dict, float], float | None]:
    return lambda m, fitness: _get(m, key)


def _fall(m: dict, fitness: float) -> float | None:
    return _get(m, "fall_penalty_m")


def _survival(m: dict, fitness: float) -> float | None:
    rate = _get(m, "fall_rate")
    return None if rate is None else 1.0 - rate


@dataclass(frozen=True)
class Objective:
    """One objective: its name, direction, unit and how it is read from metrics."""

    name: str
    """Config name, e.g. 'dx'."""
    maximise: bool
    """True: larger is better; False: smaller is better."""
    label: str
    """Axis label with its unit, e.g. 'dx (m)'."""
    value_fn: Callable[[dict, float], float | None]
    """(metrics, scalar fitness) -> the natural value, None where it is not defined."""
    doc: str
    """One line: what it is."""


OBJECTIVES: dict[str, Objective] = {
    o.name: o
    for o in (
        Objective("dx", True, "dx (m)", _key("dx_m"), "forward distance of P, up to a fall"),
        Objective("speed", True, "speed (m/s)", _speed,
                  "speed_m_s when logged, else dx over the walked time (to a fall)"),
        Objective("straightness", True, "straightness dx-|dy| (m)", _key("straightness_m"),
                  "thesis eq. 4.1, dx - |dy|"),
        Objective("drift", False, "|dy| (m)", _abs_of("dy_m"), "sideways drift |dy|"),
        Objective("heading", False, "|heading change| (deg)", _abs_of("heading_change_deg"),
                  "absolute change of the torso's heading"),
        Objective("energy", False, "energy (J)", _key("energy_j"),
                  "mechanical energy of the servos, up to a fall"),
        Objective("abs", False, "ABS (m)", _key("abs_m"),
                  "accumulative backwards sway, thesis eq. 4.3"),
        Objective("fall", False, "fall penalty (m)", _fall,
                  "fall penalty (robust runs: its mean over the variants)"),
        Objective("survival", True, "survival (1 - fall rate)", _survival,
                  "share of the robust variants walked without a fall (robust runs only)"),
        Objective("fitness", True, "fitness (m)", lambda m, f: f, "the run's scalar fitness"),
    )
}  # fmt: skip
"""Objective name -> its definition; ``[search.nsga2] objectives`` names these."""
ROBUST_ONLY = ("survival",)
"""Objectives defined only with robust evaluation (``robust.trials`` > 0)."""


def _usable(metrics: dict | None, fitness: float) -> bool:
    return (
        metrics is not None
        and not bool(metrics.get("unstable", False))
        and math.isfinite(float(fitness))
    )


def values(
    names: Sequence[str], metrics: Sequence[dict | None], fitness: Sequence[float]
) -> np.ndarray:
    """Natural objective values of each individual.

    Args:
      names: objective names (keys of ``OBJECTIVES``).
      metrics: each individual's metrics (None: not evaluated).
      fitness: each individual's scalar fitness (-inf/NaN: unusable).

    Returns:
      (N, len(names)) float64; NaN where a value is missing and in every column of an
      unusable individual (non-finite fitness, unstable physics, no metrics).
    """
    out = np.full((len(metrics), len(names)), np.nan)
    objs = [OBJECTIVES[n] for n in names]
    for i, (m, f) in enumerate(zip(metrics, fitness, strict=True)):
        if not _usable(m, f):
            continue
        for j, o in enumerate(objs):
            v = o.value_fn(m, float(f))
            if v is not None and math.isfinite(v):
                out[i, j] = v
    return out


def minimised(names: Sequence[str], natural: np.ndarray) -> np.ndarray:
    """The sorting's form of ``values``: maximised objectives negated, NaN -> ``WORST``.

    Args:
      names: objective names of the columns.
      natural: (N, n_obj) from ``values``.

    Returns:
      (N, n_obj) float64, every value finite; smaller is better in every column.
    """
    sign = np.array([-1.0 if OBJECTIVES[n].maximise else 1.0 for n in names])
    f = np.asarray(natural, dtype=np.float64) * sign
    return np.where(np.isfinite(f), np.clip(f, -WORST, WORST), WORST)


def violations(metrics: Sequence[dict | None], fitness: Sequence[float]) -> np.ndarray:
    """How badly each individual fell, for falls as a constraint (Deb's constrained
    domination): 0 for one that did not fall.

    Args:
      metrics: each individual's metrics (None: not evaluated).
      fitness: each individual's scalar fitness.

    Returns:
      (N, 2) float64 rows (fall share, -time to fall in s), compared in that order,
      smaller is better: the fall share is 'fall_rate' of a robust individual (the
      share of its variants it fell on), else 1 when it fell; a later fall is a
      smaller violation. An unusable individual (``values``) is (inf, 0); one that did
      not fall is (0, 0).
    """
    out = np.zeros((len(metrics), 2))
    for i, (m, f) in enumerate(zip(metrics, fitness, strict=True)):
        if not _usable(m, f):
            out[i] = (np.inf, 0.0)
        elif m.get("fell"):
            share = _get(m, "fall_rate")
            out[i] = (1.0 if share is None else share, -(_get(m, "time_to_fall_s") or 0.0))
    return out


def describe(names: Sequence[str]) -> list[dict[str, Any]]:
    """JSON descriptions of objectives: name, direction, label and what it is."""
    return [
        {
            "name": n,
            "direction": "maximise" if OBJECTIVES[n].maximise else "minimise",
            "label": OBJECTIVES[n].label,
            "doc": OBJECTIVES[n].doc,
        }
        for n in names
    ]


__all__ = [
    "OBJECTIVES",
    "ROBUST_ONLY",
    "WORST",
    "Objective",
    "describe",
    "minimised",
    "values",
    "violations",
]
