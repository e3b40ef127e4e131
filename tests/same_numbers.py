"""Comparing results with data pinned on another machine.

evogait promises the same bits for the same config and seed on every CPU backend, worker
count and interruption, on one machine; the tests that check that compare exactly. Data
pinned on another CPU can differ in the last bits: numpy picks its reduction loops by
the CPU's SIMD extensions (AVX-512 or not), and a sum of the same numbers in another
order rounds differently (seen here: the 15th significant digit of a stage's mean and
worst fitness). Such a comparison allows a relative 1e-9, far below what any redesign
moves, and is exact for everything that is not a float.
"""

from __future__ import annotations

import math
from typing import Any

REL = 1e-9


def differences(a: Any, b: Any, where: str = "") -> list[str]:
    """Where ``a`` and ``b`` differ beyond the last bits (empty: the same results)."""
    if isinstance(a, float) or isinstance(b, float):
        ok = isinstance(a, int | float) and isinstance(b, int | float)
        ok = ok and (a == b or math.isclose(a, b, rel_tol=REL, abs_tol=REL))
        return [] if ok else [f"{where}: {a!r} != {b!r}"]
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{where}: keys {sorted(a.keys() ^ b.keys())} differ"]
        return [d for k in a for d in differences(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} != {len(b)} items"]
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def assert_same_numbers(a: Any, b: Any) -> None:
    """``a`` equals ``b`` up to another CPU's last bits (see the module docstring)."""
    found = differences(a, b)
    assert not found, "; ".join(found[:5])
