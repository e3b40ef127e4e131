"""Fitness of genomes: simulate, take the thesis' metrics, weigh them (eq. 4.1-4.4)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from evogait import units
from evogait.evolve.config import FitnessConfig, RunConfig
from evogait.evolve.ga import gait_of
from evogait.gait import Gait
from evogait.metrics import compute_metrics, cycle_continuity
from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario


def fitness_of(metrics: dict, continuity_rad: float, w: FitnessConfig) -> float:
    """Weighted fitness (maximised). A numerically unstable rollout gets -inf.

    F = D - w_fall * fall_penalty - w_abs * ABS - w_zmp * zmp_error - w_energy * energy
        - w_cont * cycle_continuity, with D = dx - |dy| (eq. 4.1) or the distance (2.4).
    """
    if metrics["unstable"]:
        return float("-inf")
    d = metrics["straightness_m"] if w.distance == "straightness" else metrics["distance_m"]
    f = d - w.fall * metrics["fall_penalty_m"] - w.abs * metrics["abs_m"]
    f -= w.zmp_error * (metrics["zmp_error_m"] or 0.0)
    f -= w.energy * metrics["energy_j"] + w.cycle_continuity * continuity_rad
    return float(f) if np.isfinite(f) else float("-inf")


class Evaluator:
    """Evaluates (n, M, T) genomes on a stage's robot with a reusable simulator."""

    def __init__(self, cfg: RunConfig, template: Gait):
        self.cfg = cfg
        self.template = template
        self.sim = Simulator(num_threads=cfg.workers)

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def scenario(self, mass_kg: float) -> Scenario:
        base = RobotParams(mass_kg=mass_kg)
        robot = replace(base, servo=replace(base.servo, moving_speed=self.cfg.moving_speed))
        return Scenario(robot=robot, num_cycles=self.cfg.num_cycles)

    def __call__(self, genomes: np.ndarray, mass_kg: float) -> tuple[np.ndarray, list[dict]]:
        """Returns (fitness (n,), metrics dict per genome)."""
        sc = self.scenario(mass_kg)
        gaits = [gait_of(g, self.template) for g in genomes]
        trajs = self.sim.run(gaits, sc)
        z_fall, penalty = pose.fall_limits(build_model(sc.robot))
        ids = np.array(self.template.motor_ids)
        fit, out = [], []
        for gait, traj in zip(gaits, trajs, strict=True):
            m = compute_metrics(traj, z_fall, penalty)
            cont = cycle_continuity(units.ticks_to_rad(gait.table.T, ids).T)
            m["cycle_continuity_rad"] = cont
            f = fitness_of(m, cont, self.cfg.fitness)
            m["fitness"] = f if np.isfinite(f) else None
            fit.append(f)
            out.append(m)
        return np.array(fit), out
