"""Threads backend (default): native multi-threaded ``mujoco.rollout``, pool kept across calls."""

from __future__ import annotations

import numpy as np

from evogait.evaluate.base import EvalSpec, Result, evaluate_genomes
from evogait.sim.rollout import Simulator


class ThreadEvaluator:
    """All genomes of a generation in one batched rollout on ``num_workers`` threads."""

    backend = "threads"

    def __init__(self, num_workers: int):
        self.num_workers = num_workers
        self.sim = Simulator(num_threads=num_workers)

    def __call__(self, spec: EvalSpec, genomes: np.ndarray, mass_kg: float) -> Result:
        return evaluate_genomes(self.sim, spec, genomes, mass_kg)

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> ThreadEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
