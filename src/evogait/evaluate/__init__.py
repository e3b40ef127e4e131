"""Evaluation backends behind one interface: threads (default), processes, Ray.

``BACKENDS`` lists them; ``make_evaluator(backend, num_workers, address)`` builds one.
Ray is imported only by the Ray backend.
"""

from __future__ import annotations

from evogait.evaluate.base import EvalSpec, Evaluator, evaluate_genomes

BACKENDS = ("threads", "processes", "ray")


def make_evaluator(backend: str, num_workers: int, address: str | None = None) -> Evaluator:
    """An evaluator of the named backend with ``num_workers`` workers.

    Args:
      backend: one of BACKENDS.
      num_workers: threads, processes or Ray actors.
      address: Ray cluster address ("HOST:PORT" or "auto"); None starts a local Ray.
    """
    if backend == "threads":
        from evogait.evaluate.threads import ThreadEvaluator

        return ThreadEvaluator(num_workers)
    if backend == "processes":
        from evogait.evaluate.processes import ProcessEvaluator

        return ProcessEvaluator(num_workers)
    if backend == "ray":
        from evogait.evaluate.ray import RayEvaluator

        return RayEvaluator(num_workers, address)
    raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")


__all__ = ["BACKENDS", "EvalSpec", "Evaluator", "evaluate_genomes", "make_evaluator"]
