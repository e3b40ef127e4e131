"""What an adaptation hands on: its gait as played, its candidates, their simulated trials.

After the search, every gait offered is scored on the same M residual trials of the
robot as it is (``ranges.residual_ranges`` of the identified robot, key (seed,
CHECK_STAGE, 0); with compensation the compensated gait is what plays there, so each
servo's shift meets that servo's own latency). ``residual_trials`` gives per gait the
search's own fitness (its aggregate over the M trials), the mean forward speed and its
spread, the mean descriptor (forward speed m/s, lateral speed m/s, turn rate deg/s)
and the fall rate.

The candidates (``gather``), at most MAX_CANDIDATES, distinct: the run's result (its
best.json), the start gait, CMA-ES's final mean, the best member of each generation a
checkpoint keeps (the last ``evolve.checkpoint.KEEP_LAST``), then the last generation's
members by their fitness; each as it would be played (``played``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from evogait.adapt.candidates import Candidate
from evogait.adapt.deadtime import compensate
from evogait.adapt.ranges import residual_ranges
from evogait.evolve.config import RunConfig
from evogait.gait import Gait, gait_from_dict, gait_to_dict
from evogait.robot.file import RobotFile

CHECK_STAGE = 1000
"""Stage of the variant key (seed, CHECK_STAGE, 0) of the candidates' residual trials:
above any run's stages, so they are drawn apart from the search's own trials."""
VALIDATION_STAGE = 1001
"""Stage of the variant key of the candidates' new trials of the search's own ranges."""
MAX_CANDIDATES = 10
"""Most candidates offered for the trials on the robot."""


@dataclass(frozen=True)
class TrialScore:
    """What M simulated trials say of one gait."""

    fitness: float | None
    """The search's fitness over the M trials (its aggregate; None: not finite)."""
    speed_m_s: float
    """Mean forward speed (``metrics.forward_speed``) over the trials."""
    speed_sd_m_s: float
    """Its standard deviation over the trials (sample sd; 0 for one trial)."""
    descriptor: tuple[float, float, float]
    """Mean forward speed m/s, lateral speed m/s, turn rate deg/s."""
    fall_rate: float
    """Share of the trials it fell in."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "fitness": self.fitness,
            "speed_m_s": self.speed_m_s,
            "speed_sd_m_s": self.speed_sd_m_s,
            "descriptor": list(self.descriptor),
            "fall_rate": self.fall_rate,
        }


def _mean(values: list[float | None]) -> float:
    got = [v for v in values if v is not None]
    return float(np.mean(got)) if got else 0.0


def _scenario(cfg: RunConfig, overrides: Any):  # noqa: ANN202 - a Scenario
    """The run's scenario (mass, rollout time, servo) on the robot of ``overrides``."""
    from evogait.sim.scenario import Scenario

    sim_cfg = cfg.simulation
    return Scenario.for_robot(
        cfg.stages[0].mass_kg,
        robot=sim_cfg.robot,
        moving_speed=sim_cfg.moving_speed,
        sim_dt=sim_cfg.sim_dt,
        servo=sim_cfg.servo,
        model=overrides,
        duration_s=sim_cfg.duration_s,
    )


def residual_trials(
    gaits: Sequence[Gait],
    robot_file: RobotFile,
    cfg: RunConfig,
    num_trials: int,
    workers: int = 2,
) -> list[TrialScore]:
    """Score ``gaits`` on the same ``num_trials`` residual trials of the identified robot.

    Args:
      gaits: the gaits, each as it plays (compensated where that is on).
      robot_file: the identified robot (not equalised: the robot as it is).
      cfg: the adaptation's run (mass, rollout time, fitness and its aggregate, seed).
      num_trials: M.
      workers: simulation threads (never change a number).

    Returns:
      One TrialScore per gait, in order.
    """
    from evogait.robust.sampler import variants

    scenario = _scenario(cfg, robot_file.model.overrides)
    robot = scenario.robot
    robots = variants((cfg.seed, CHECK_STAGE, 0), num_trials, residual_ranges(robot), robot)
    return _scores(gaits, scenario, robots, cfg, workers)


def search_trials(
    gaits: Sequence[Gait], cfg: RunConfig, num_trials: int, workers: int = 2
) -> list[TrialScore]:
    """Score ``gaits`` (as the search found them) on ``num_trials`` new trials of the
    search's own robot and ranges (``[randomise]``: around the identified values), key
    (seed, VALIDATION_STAGE, 0): the search's fitness, on trials none of its members met."""
    from evogait.robust.sampler import variants

    scenario = _scenario(cfg, cfg.simulation.model.overrides)
    key = (cfg.seed, VALIDATION_STAGE, 0)
    robots = variants(key, num_trials, cfg.randomise, scenario.robot)
    return _scores(gaits, scenario, robots, cfg, workers)


def _scores(
    gaits: Sequence[Gait], scenario: Any, robots: list, cfg: RunConfig, workers: int
) -> list[TrialScore]:
    """Each gait's TrialScore over the rollouts of ``robots`` (variants of ``scenario``)."""
    from evogait.robust.aggregate import aggregate_fitness
    from evogait.score import score_batch
    from evogait.sim.rollout import Simulator

    gaits = list(gaits)
    with Simulator(workers) as sim:
        trajs = sim.run_variants(gaits, scenario, robots)
    per_trial = [  # [trial][gait]
        [
            s.metrics
            for s in score_batch(
                trajs[k], gaits, replace(scenario, robot=r), cfg.fitness, cfg.search.num_timestamps
            )
        ]
        for k, r in enumerate(robots)
    ]
    values = np.array([[_fitness(t[i]) for t in per_trial] for i in range(len(gaits))])
    fell = np.array([[bool(t[i]["fell"]) for t in per_trial] for i in range(len(gaits))])
    agg = aggregate_fitness(values, fell, cfg.robust)
    out = []
    for i in range(len(gaits)):
        trials = [t[i] for t in per_trial]
        speeds = [m["forward_speed_m_s"] for m in trials if m["forward_speed_m_s"] is not None]
        sd = float(np.std(speeds, ddof=1)) if len(speeds) > 1 else 0.0
        out.append(
            TrialScore(
                fitness=float(agg[i]) if np.isfinite(agg[i]) else None,
                speed_m_s=_mean(speeds),
                speed_sd_m_s=sd,
                descriptor=(
                    _mean([m["forward_speed_m_s"] for m in trials]),
                    _mean([m["lateral_speed_m_s"] for m in trials]),
                    _mean([m["turn_rate_deg_s"] for m in trials]),
                ),
                fall_rate=float(fell[i].mean()),
            )
        )
    return out


def _fitness(metrics: dict) -> float:
    f = metrics.get("fitness")
    return -np.inf if f is None else float(f)


def played(gait: Gait, robot_file: RobotFile, on: bool, mass_kg: float) -> tuple[Gait, dict]:
    """``gait`` as it plays on the identified robot, and each servo's shift (s).

    With compensation on and servos of different latencies, ``deadtime.compensate``'s
    table; else the gait as found (shifts all 0).
    """
    robot = robot_file.params(mass_kg)
    shifted, shifts = compensate(gait, robot)
    if not on or not any(shifts.values()):
        return gait, {sid: 0.0 for sid in shifts}
    return shifted, shifts


def _key(gait: Gait) -> str:
    doc = gait_to_dict(gait)
    return json.dumps([doc["period_s"], doc["motor_ids"], doc["params"]], sort_keys=True)


def gather(run_dir: Path, cfg: RunConfig, template: Gait) -> list[tuple[str, Gait, dict]]:
    """The distinct gaits a finished run offers, as found (not compensated), in order.

    Args:
      run_dir: the finished run.
      cfg: its config.
      template: its start gait (``evolve.problem.start_gait``).

    Returns:
      (name, gait, meta) for at most MAX_CANDIDATES gaits (module docstring).
    """
    from evogait.evolve import make_strategy
    from evogait.evolve.checkpoint import list_checkpoints, load_checkpoint
    from evogait.evolve.problem import make_run_problem

    problem = make_run_problem(cfg, template)
    best_doc = json.loads((run_dir / "best.json").read_text(encoding="utf-8"))
    found: list[tuple[str, Gait, dict]] = [
        ("result", gait_from_dict(best_doc, str(run_dir / "best.json")), {"source": "result"}),
        ("start", template, {"source": "start"}),
    ]
    states = [(p, load_checkpoint(p)) for p in list_checkpoints(run_dir) if p.suffix == ".npz"]
    states.reverse()  # newest first
    if states:
        strategy = make_strategy(cfg.search.strategy, cfg.search)
        last = strategy.state_class.from_dict(states[0][1])
        es, _ = strategy.replay(last)
        # The distribution mean in phenotype space (within the bounds): CMA's estimate.
        x = np.asarray(es.result.xfavorite, dtype=np.float64)
        genome = last.mean.ravel() + strategy.scale * x
        genome = np.clip(genome, strategy.lo, strategy.hi).reshape(last.mean.shape)
        g = states[0][1]["generation"]
        found.append(("mean", problem.decode(genome), {"source": "mean", "generation": g}))
    ranked: list[tuple[str, Gait, dict]] = []
    for i, (_, state) in enumerate(states):
        fit = np.where(np.isfinite(state["fitness"]), state["fitness"], -np.inf)
        order = np.argsort(-fit, kind="stable")
        g = int(state["generation"])
        picks = order if i == 0 else order[:1]
        for rank, k in enumerate(picks):
            meta = {
                "source": "best of its generation" if rank == 0 else "member",
                "generation": g,
                "member": int(k),
                "search_fitness": float(fit[k]) if np.isfinite(fit[k]) else None,
            }
            name = f"g{g:04d}_best" if rank == 0 else f"g{g:04d}_m{int(k):02d}"
            ranked.append((name, problem.decode(state["population"][k]), meta))
    # Each generation's best first (newest first), then the newest's other members.
    bests = [r for r in ranked if r[2]["source"] != "member"]
    found += bests + [r for r in ranked if r[2]["source"] == "member"]
    out, seen = [], set()
    for name, gait, meta in found:
        key = _key(gait)
        if key not in seen:
            seen.add(key)
            out.append((name, gait, meta))
        if len(out) == MAX_CANDIDATES:
            break
    return out


def candidates_of(
    found: Sequence[tuple[str, Gait, dict]], scores: Sequence[TrialScore], shifts: Sequence[dict]
) -> list[Candidate]:
    """The candidate set's entries: each gait (as played) with its trials' numbers."""
    out = []
    for (name, gait, meta), score, shift in zip(found, scores, shifts, strict=True):
        out.append(
            Candidate(
                name=name,
                gait=gait,
                sim_speed_m_s=score.speed_m_s,
                sim_speed_sd_m_s=score.speed_sd_m_s,
                descriptor=score.descriptor,
                meta={
                    "adapt": {**meta, "shifts_s": {str(k): v for k, v in shift.items()}},
                    "sim_trials": score.as_dict(),
                },
            )
        )
    return out


__all__ = [
    "CHECK_STAGE",
    "MAX_CANDIDATES",
    "TrialScore",
    "candidates_of",
    "gather",
    "played",
    "residual_trials",
]
