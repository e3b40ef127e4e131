"""Run configuration of an evolution: validated, frozen, written to ``config.json``.

Config files are TOML (or JSON) with the sections below; unknown keys, wrong types and
impossible values are rejected with one line naming the key. The thesis' defaults
(chapter 4): population 100, 1000 generations, the best 10 kept, tournaments of 10,
constrained uniform crossover, constrained mutation at a 5 % per-gene rate.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class InitConfig(_Strict):
    """Where generation 0 comes from (thesis 4.1)."""

    source: Literal["gait", "population", "random"] = "gait"
    """'gait': mutated copies of a gait; 'population': an earlier run's final population;
    'random': uniform random matrices within the servo range."""
    gait: str = "original"
    """Built-in gait name or gait file, for source 'gait' (and the time base of 'random')."""
    population: str | None = None
    """Run directory whose final population seeds this run, for source 'population'."""
    seconds_per_phase: float = Field(0.86, gt=0)
    """Time base of the built-in original gait in s per phase unit."""
    mutation_rate: float = Field(0.2, ge=0, le=1)
    """Per-gene mutation rate used to make the initial copies."""


class FitnessConfig(_Strict):
    """Fitness = straightness (eq. 4.1) - fall penalty (4.2) - weighted penalties (4.4)."""

    distance: Literal["straightness", "euclidean"] = "straightness"
    """'straightness' = dx - |dy| (eq. 4.1); 'euclidean' = eq. 2.4."""
    fall: float = Field(1.0, ge=0)
    """Weight of the fall penalty (eq. 4.2)."""
    abs: float = Field(0.0, ge=0)
    """Weight of the accumulative backwards sway (eq. 4.3/4.4: 1 = F - ABS)."""
    zmp_error: float = Field(0.0, ge=0)
    """Weight of the RMS ZMP error in m."""
    energy: float = Field(0.0, ge=0)
    """Weight of the servos' mechanical work in J."""
    cycle_continuity: float = Field(0.0, ge=0)
    """Weight of the wrap-around jump of the gait in rad."""


class StageConfig(_Strict):
    """One step of the weight curriculum; each starts from the previous final population."""

    mass_kg: float = Field(gt=0)
    """Total robot mass for this stage."""
    generations: int = Field(ge=1)
    """Generations in this stage (generation 0 is the evaluated initial population)."""


class RunConfig(_Strict):
    """Everything that decides an evolution run; the seed is its only randomness."""

    name: str = "run"
    """Label of the run."""
    seed: int = Field(0, ge=0)
    """Root seed: generation g of stage s draws from default_rng([seed, s, g])."""
    population_size: int = Field(100, ge=2)
    """Individuals per generation (thesis: 100)."""
    num_elites: int = Field(10, ge=0)
    """Best individuals copied unchanged into the next generation (thesis: 10)."""
    selection: Literal["tournament", "group_winners"] = "tournament"
    """'tournament': fittest of a random group, twice per child (final thesis version);
    'group_winners': the winners of num_groups groups breed at random (iteration 1)."""
    tournament_size: int = Field(10, ge=1)
    """Group size of a tournament, or number of groups for 'group_winners' (thesis: 10)."""
    crossover: Literal["uniform", "constrained"] = "constrained"
    """Uniform crossover per gene; 'constrained' keeps second-parent genes within the
    main parent's range of motion (fig. 4.4)."""
    crossover_min_range: float = Field(2.0, ge=0)
    """Smallest half-width of that range in ticks (so plateaus can still change)."""
    mutation: Literal["single", "group", "constrained"] = "constrained"
    """Gaussian single-gene, group (neighbours k/3) or constrained mutation (thesis 4.5)."""
    mutation_rate: float = Field(0.05, ge=0, le=1)
    """Per-gene mutation probability (thesis: 5-10 %)."""
    mutation_sigma: float = Field(10.0, ge=0)
    """Step scale of single/group mutation in ticks."""
    mutation_min_step: float = Field(2.0, ge=0)
    """Smallest average change used by constrained mutation, ticks."""
    closure_strength: float = Field(0.0, ge=0, le=1)
    """Cycle-closure guidance: fraction of the first/last-timestamp gap closed per child."""
    num_timestamps: int = Field(40, ge=3)
    """Columns of the genome matrix (motors x timestamps)."""
    num_cycles: int = Field(5, ge=1)
    """Gait cycles per evaluation (thesis: 5)."""
    moving_speed: int = Field(0, ge=0, le=1023)
    """AX-12 moving-speed register during evaluation (0 = maximum)."""
    sim_dt: float = Field(0.0025, gt=0, le=0.01)
    """Physics step in s; 2.5 ms keeps the fitness ranking of 1 ms (Spearman >= 0.974,
    benchmarks/timestep_study.py)."""
    backend: Literal["threads", "processes", "ray"] = "threads"
    """Evaluation backend (results do not depend on it)."""
    workers: int = Field(2, ge=1)
    """Threads, worker processes or Ray actors (results do not depend on it)."""
    address: str | None = None
    """Ray cluster address (HOST:PORT or 'auto'); none starts a local Ray for the run."""
    init: InitConfig = InitConfig()
    fitness: FitnessConfig = FitnessConfig()
    stages: tuple[StageConfig, ...] = (StageConfig(mass_kg=0.58, generations=1000),)
    """Weight curriculum, e.g. 0.58 -> 1.3 -> 1.5 -> 1.7 kg."""

    @model_validator(mode="after")
    def _check(self) -> RunConfig:
        if self.num_elites >= self.population_size:
            raise ValueError(
                f"num_elites ({self.num_elites}) must be smaller than population_size "
                f"({self.population_size})"
            )
        if self.tournament_size > self.population_size:
            raise ValueError(
                f"tournament_size ({self.tournament_size}) is larger than population_size "
                f"({self.population_size})"
            )
        ratio = 0.02 / self.sim_dt  # trajectories are recorded every 20 ms
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"sim_dt ({self.sim_dt}) must divide 0.02 s (the recording step)")
        if not self.stages:
            raise ValueError("stages is empty")
        if self.init.source == "population" and not self.init.population:
            raise ValueError("init.population must name a run directory for source 'population'")
        return self


class ConfigError(ValueError):
    """A config that cannot be used; the message is one line naming the key."""


def _one_line(exc: ValidationError, source: str) -> str:
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"]) or "config"
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    return f"{source}: {loc}: {msg}"


def parse_config(data: dict, source: str = "config") -> RunConfig:
    """Validate a config mapping; raises ConfigError with one line naming the key."""
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_one_line(exc, source)) from None


def load_config(path: str | Path) -> RunConfig:
    """Read a TOML or JSON config file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read config ({exc.strerror or exc})") from None
    try:
        data = json.loads(text) if p.suffix == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        kind = "JSON" if p.suffix == ".json" else "TOML"
        raise ConfigError(f"{p}: not valid {kind}: {exc}") from None
    return parse_config(data, str(p))


# The README's main job: a short evolution on the light model that finishes in minutes
# on a 2-core laptop and beats the original gait.
QUICK = RunConfig(
    name="quick",
    population_size=24,
    num_elites=3,
    tournament_size=4,
    fitness=FitnessConfig(abs=0.0),
    stages=(StageConfig(mass_kg=0.58, generations=20),),
)
