"""What every evaluation backend shares: the picklable task and the function it runs.

A backend receives whole gaits (genomes) and returns their fitness and metrics; the
thesis' own fix for its lab (send the controller once, not per timestep). Evaluation is
deterministic and each rollout independent, so every backend and worker count gives
bit-identical results.

Example:
  >>> from evogait.evaluate import make_evaluator
  >>> from evogait.evolve.config import QUICK
  >>> from evogait.evolve import ga
  >>> from evogait.gait import original_gait
  >>> spec = EvalSpec.from_config(QUICK.model_copy(update={"num_cycles": 1}), original_gait())
  >>> genomes = ga.genome_of(original_gait(), 40)[None]
  >>> with make_evaluator("threads", 1) as evaluate:
  ...     fitness, metrics = evaluate(spec, genomes, 0.58)
  >>> fitness.shape
  (1,)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from evogait import units
from evogait.evolve.config import FitnessConfig, RunConfig
from evogait.evolve.ga import gait_of
from evogait.fitness import fitness_of
from evogait.gait import Gait
from evogait.metrics import compute_metrics, cycle_continuity
from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario


@dataclass(frozen=True)
class EvalSpec:
    """Everything a worker needs besides the genomes; plain, picklable data."""

    template: Gait
    """Gait whose motors, hold pose and period the genomes use."""
    fitness: FitnessConfig
    num_cycles: int
    moving_speed: int
    sim_dt: float

    @classmethod
    def from_config(cls, cfg: RunConfig, template: Gait) -> EvalSpec:
        return cls(template, cfg.fitness, cfg.num_cycles, cfg.moving_speed, cfg.sim_dt)

    def scenario(self, mass_kg: float) -> Scenario:
        base = RobotParams(mass_kg=mass_kg, sim_dt=self.sim_dt)
        robot = replace(base, servo=replace(base.servo, moving_speed=self.moving_speed))
        return Scenario(robot=robot, num_cycles=self.num_cycles)


Result = tuple[np.ndarray, list[dict]]


def evaluate_genomes(sim: Simulator, spec: EvalSpec, genomes: np.ndarray, mass_kg: float) -> Result:
    """Simulate (n, M, T) genomes on a robot of ``mass_kg``.

    Returns:
      (fitness (n,), one metrics dict per genome incl. 'fitness', 'cycle_continuity_rad'
      and 'sim_steps', the physics steps actually simulated).
    """
    sc = spec.scenario(mass_kg)
    gaits = [gait_of(g, spec.template) for g in genomes]
    trajs = sim.run(gaits, sc)
    z_fall, penalty = pose.fall_limits(build_model(sc.robot))
    ids = np.array(spec.template.motor_ids)
    fit, out = [], []
    for gait, traj in zip(gaits, trajs, strict=True):
        m = compute_metrics(traj, z_fall, penalty)
        cont = cycle_continuity(units.ticks_to_rad(gait.table.T, ids).T)
        m["cycle_continuity_rad"] = cont
        f = fitness_of(m, cont, spec.fitness)
        m["fitness"] = f if np.isfinite(f) else None
        m["sim_steps"] = int(traj.extra.get("sim_steps", 0))
        fit.append(f)
        out.append(m)
    return np.array(fit, dtype=float), out


class Evaluator(Protocol):
    """Backend interface.

    Use: ``with make_evaluator(...) as evaluate: fit, metrics = evaluate(spec, genomes, mass)``.
    """

    backend: str
    num_workers: int

    def __call__(self, spec: EvalSpec, genomes: np.ndarray, mass_kg: float) -> Result: ...

    def close(self) -> None: ...

    def __enter__(self) -> Evaluator: ...

    def __exit__(self, *exc: object) -> None: ...


def split(n: int, parts: int) -> list[np.ndarray]:
    """Contiguous, nearly equal index batches: one per worker per generation."""
    return [b for b in np.array_split(np.arange(n), max(1, min(parts, n))) if b.size]


def merge(n: int, batches: list[np.ndarray], results: list[Result]) -> Result:
    fit = np.empty(n)
    metrics: list[dict] = [{}] * n
    for idx, (f, m) in zip(batches, results, strict=True):
        fit[idx] = f
        for i, mi in zip(idx, m, strict=True):
            metrics[i] = mi
    return fit, metrics
