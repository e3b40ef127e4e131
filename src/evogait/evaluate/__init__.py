"""Evaluation backends behind one interface: threads (default), processes, Ray, Warp.

``BACKENDS`` is the registry (name -> "module:class", imported on use, so Ray is imported
only by the Ray backend and listing the names imports no simulator); config literals
and command-line choices derive from it. ``make_evaluator(backend, num_workers,
address)`` builds one; ``EvalSpec`` and ``evaluate_genomes`` live in ``evaluate.base``.

May import: ``sim``, ``robot``, ``gait``, ``balance``, ``fitness``, ``score``, ``robust``
(a trial's robot variant) and the base (``errors``, ``section``, ``registry``); never
``evolve``, ``viz``, ``cli``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from evogait.registry import resolve

if TYPE_CHECKING:
    from evogait.evaluate.base import DecodeFn, EvalSpec, Evaluator, evaluate_genomes

BACKENDS: dict[str, str] = {
    "threads": "evogait.evaluate.threads:ThreadEvaluator",
    "processes": "evogait.evaluate.processes:ProcessEvaluator",
    "ray": "evogait.evaluate.ray:RayEvaluator",
    "warp": "evogait.evaluate.warp:WarpEvaluator",
}
"""Backend name -> its evaluator class, as "module:class" (imported by make_evaluator)."""


CPU_ENGINE, WARP_ENGINE = "mujoco", "mujoco-warp"


def engine_of(backend: str) -> str:
    """The physics a backend runs: CPU MuJoCo (float64; every CPU backend gives the same
    bits) or MuJoCo Warp (float32; close to, not the same as, the CPU result)."""
    return WARP_ENGINE if backend == "warp" else CPU_ENGINE


def make_evaluator(
    backend: str, num_workers: int, address: str | None = None, device: str | None = None
) -> Evaluator:
    """An evaluator of the named backend with ``num_workers`` workers.

    Args:
      backend: a key of BACKENDS.
      num_workers: threads, processes or Ray actors (unused by warp).
      address: Ray cluster address ("HOST:PORT" or "auto"); None starts a local Ray.
      device: Warp device of the warp backend ("cpu", "cuda:0"); None: the first GPU.
    """
    cls = resolve(BACKENDS, backend, "backend")
    if backend == "ray":
        return cls(num_workers, address)
    if backend == "warp":
        return cls(num_workers, device)
    return cls(num_workers)


def __getattr__(name: str) -> Any:  # the simulator is imported only when it is used
    if name in {"DecodeFn", "EvalSpec", "Evaluator", "evaluate_genomes"}:
        from evogait.evaluate import base

        return getattr(base, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BACKENDS",
    "CPU_ENGINE",
    "WARP_ENGINE",
    "DecodeFn",
    "EvalSpec",
    "Evaluator",
    "engine_of",
    "evaluate_genomes",
    "make_evaluator",
]
