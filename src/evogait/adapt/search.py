"""The adaptation search: a short CMA-ES run from a gait on one identified robot.

``adapt_config`` is the run: like ``experiments/fast_walk_check.toml`` (CMA-ES over the
oscillator genome initialised from the start gait, the period evolved under the speed
cap, the start kept until a candidate beats it; fitness: speed in the gait's direction
less the heading change and the walk check's shortfall; the CVaR of the worst half of K
trials less the fall rate), on the robot of a robot file and its K trials drawn from
``ranges.around_identified`` (the same K for every member of a generation: the robust
evaluation's common random numbers). With compensation (``deadtime``) the search meets
the robot as a compensated gait meets it, every servo at its smallest latency
(``search_model``), and its result is compensated for the robot afterwards.

The budget (``plan_generations``) turns minutes into generations once, when the run is
made: one generation of the start gait is timed on this machine and the minutes left
after the timing and the candidates' simulation are divided by it. The generations are
then part of the run's config, so that a resumed run does what the uninterrupted one
does, generation for generation.

Profiles (``PROFILES``) by direction: 'forward' searches the symmetric genome of the
fast walk (2 harmonics, left = right half a cycle later); 'backward', 'left' and
'right' the free genome of the steering walks (4 harmonics per joint), as
``experiments/*_walk_check.toml`` searched them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from evogait.adapt.deadtime import equalised
from evogait.adapt.ranges import around_identified
from evogait.evolve.config import MAX_GENERATIONS, RunConfig, parse_config
from evogait.gait import Gait
from evogait.robot.file import RobotFile, RobotModel
from evogait.robot.params import RobotParams

MIN_PERIOD_S = 0.4
"""Shortest period the period gene asks for (the fast walk's searches)."""
MAX_PERIOD_S = 2.0
"""Longest period (the steering searches), or 1.5x the start's period if that is longer."""
WALK_WEIGHT = 0.02
"""Fitness cost per unit of the walk check's shortfall, m/s (the fast walk's)."""


@dataclass(frozen=True)
class Profile:
    """How one direction of travel is searched and scored."""

    direction: str
    """``[fitness] direction``: forward, backward, left or right."""
    harmonics: int
    """Harmonics per joint of the oscillator genome."""
    symmetric: bool
    """Left leg = the right leg mirrored half a cycle later."""
    sigma0: float
    """CMA-ES's initial step, a fraction of each gene's range: small, an adaptation."""
    heading: float
    """Fitness cost per degree of heading change, m/s."""


PROFILES = MappingProxyType(
    {
        "forward": Profile("forward", 2, True, 0.01, 0.002),
        "backward": Profile("backward", 4, False, 0.006, 0.002),
        "left": Profile("left", 4, False, 0.006, 0.005),
        "right": Profile("right", 4, False, 0.006, 0.005),
    }
)
"""Direction -> its search: forward as experiments/fast_walk_check.toml (sigma0 0.01,
between its two steps' 0.02 and 0.015), the others as the steering walk-check searches
(sigma0 0.006, which their generation 0 stood at)."""
ROLE_DIRECTIONS = MappingProxyType(
    {
        "forward": "forward",
        "backward": "backward",
        "side-left": "left",
        "side-right": "right",
        "turn-left": None,
        "turn-right": None,
    }
)
"""Steering role -> its direction; None: no fitness scores a turn (``[fitness]`` has no
turn direction), so a turn is compensated only, not searched."""


@dataclass(frozen=True)
class Budget:
    """How many generations a run gets, and the timing they came from."""

    generations: int
    seconds: float
    """The share of the budget this run was given, s (0: generations given directly)."""
    s_per_generation: float | None
    """Measured wall time of one generation on this machine (None: not measured)."""
    timing_s: float
    """What the measurement itself took."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "generations": self.generations,
            "seconds": self.seconds,
            "s_per_generation": self.s_per_generation,
            "timing_s": self.timing_s,
        }


def search_model(robot_file: RobotFile, compensate: bool, mass_kg: float) -> RobotModel:
    """The overrides of the robot the search runs on: the file's, or with compensation
    the same robot every servo at its smallest latency (``deadtime.equalised``)."""
    if not compensate:
        return robot_file.model
    params = robot_file.params(mass_kg)
    common = min(params.servo.latency_of(i) for i in params.spec.servo_ids)
    servo = {k: v for k, v in robot_file.servo.items() if k != "joint_latencies_s"}
    return RobotModel(servo={**servo, "latency_s": float(common)}, body=robot_file.body)


def search_robot(robot_file: RobotFile, compensate: bool, mass_kg: float) -> RobotParams:
    """The robot the search runs on (``search_model`` applied), at ``mass_kg``."""
    params = robot_file.params(mass_kg)
    return equalised(params) if compensate else params


def adapt_config(
    robot_file: RobotFile,
    start: str,
    start_gait: Gait,
    profile: Profile,
    *,
    name: str,
    seed: int,
    mass_kg: float,
    compensate: bool,
    generations: int,
    population: int,
    trials: int,
    duration_s: float,
    workers: int = 2,
) -> RunConfig:
    """The run config of one adaptation (module docstring).

    Args:
      robot_file: the identified robot.
      start: the start gait as ``[search.init] gait`` names it (a built-in or a file).
      start_gait: that gait (its period bounds the period gene).
      profile: the search of its direction (``PROFILES``).
      name: the run's name.
      seed: the run's root seed.
      mass_kg: the robot's total mass.
      compensate: search on the equalised robot (``search_model``).
      generations: CMA-ES generations.
      population: CMA-ES population.
      trials: K, the trials every member is scored on.
      duration_s: simulated time of each rollout.
      workers: evaluation threads (never change a result).

    Returns:
      The validated RunConfig; ConfigError (one line) if a value does not fit.
    """
    model = search_model(robot_file, compensate, mass_kg)
    ranges = around_identified(robot_file, search_robot(robot_file, compensate, mass_kg))
    data = {
        "name": name,
        "seed": seed,
        "search": {
            "strategy": "cmaes",
            "representation": "oscillator",
            "population_size": population,
            "keep_start": True,
            "init": {"source": "gait", "gait": start},
            "cmaes": {"sigma0": profile.sigma0},
            "oscillator": {"harmonics": profile.harmonics, "symmetric": profile.symmetric},
            "period": {
                "evolve": True,
                "min_s": MIN_PERIOD_S,
                "max_s": max(MAX_PERIOD_S, round(1.5 * float(start_gait.period_s), 3)),
            },
        },
        "simulation": {
            "robot": robot_file.robot,
            "duration_s": duration_s,
            "model": model.model_dump(mode="json"),
        },
        "fitness": {
            "distance": "speed",
            "direction": profile.direction,
            "heading": profile.heading,
            "walk": WALK_WEIGHT,
        },
        "robust": {"trials": trials, "aggregate": "cvar", "level": 0.5, "fall_rate": 0.2},
        "randomise": ranges.model_dump(mode="json"),
        "evaluation": {"workers": workers},
        "stages": [{"mass_kg": mass_kg, "generations": generations}],
    }
    return parse_config(data, f"the adaptation of {start}")


def time_generation(cfg: RunConfig, start_gait: Gait) -> float:
    """Wall seconds of one generation of ``cfg`` here: the population and the start,
    each on the K trials of generation 0, the start gait standing in for every member
    (it stands through its trials; fallen members end theirs early)."""
    from evogait.evaluate import make_evaluator
    from evogait.evolve.problem import run_eval_spec

    ev = cfg.evaluation
    spec = run_eval_spec(cfg, None, variant_key=(cfg.seed, 0, 0))
    batch = [start_gait] * (cfg.search.population_size + 1)
    with make_evaluator(ev.backend, ev.workers, ev.address, ev.device) as evaluate:
        t0 = time.monotonic()
        evaluate(spec, batch, cfg.stages[0].mass_kg)
        return time.monotonic() - t0


def plan_generations(
    cfg: RunConfig, start_gait: Gait, seconds: float, extra_rollouts: int
) -> Budget:
    """The generations ``seconds`` of this machine buy for ``cfg``.

    Args:
      cfg: the run (its population, K and rollout time).
      start_gait: the gait timed (``time_generation``).
      seconds: the run's share of the budget.
      extra_rollouts: rollouts spent after the search (the candidates' trials), paid
        from the same share.

    Returns:
      The Budget: at least 1 generation, at most MAX_GENERATIONS.
    """
    t0 = time.monotonic()
    per_gen = time_generation(cfg, start_gait)
    timing = time.monotonic() - t0
    rollouts = (cfg.search.population_size + 1) * cfg.robust.trials
    finish = per_gen * extra_rollouts / rollouts
    left = seconds - timing - finish
    generations = int(max(1, min(MAX_GENERATIONS, left // per_gen if per_gen > 0 else 1)))
    return Budget(generations, float(seconds), float(per_gen), float(timing))


__all__ = [
    "MAX_PERIOD_S",
    "MIN_PERIOD_S",
    "PROFILES",
    "ROLE_DIRECTIONS",
    "Budget",
    "Profile",
    "adapt_config",
    "plan_generations",
    "search_model",
    "search_robot",
    "time_generation",
]
