"""Run configuration of an evolution: validated, frozen, written to ``config.json``.

A config has top-level ``name`` and ``seed`` and the sections ``[search]`` (this
module's ``SearchConfig``, with ``[search.init]``), ``[simulation]``
(``sim.config.SimulationConfig``), ``[fitness]`` (``fitness.FitnessConfig``),
``[evaluation]`` (``evaluate.config.EvaluationConfig``, never changes a result),
``[robust]`` (``robust.aggregate.RobustConfig``: fitness over K random physics variants;
off when absent), ``[randomise]`` (``robust.config.RandomiseConfig``: the variants'
ranges), ``[balance]`` (``RunBalanceConfig``: the gyro balance law every rollout plays,
``balance.config.BalanceConfig``, plus ``evolve`` and ``gain_max``: its gains as genes;
off when absent), ``[logging]`` (``LoggingConfig``: TensorBoard events beside
``metrics.jsonl``; never changes a result) and ``[[stages]]``. Config files (TOML or
JSON) and command-line flags are validated by one path, ``parse_config``
(``with_overrides`` for flags); unknown keys, wrong types and impossible values are
rejected with one line naming the key (or the flag). The flat layout of evogait <= 0.2
(every field at the top level) is still read: ``migrate_config`` moves each field into
its section. The thesis' defaults (chapter 4): population 100, 1000 generations, the
best 10 kept, tournaments of 10, constrained uniform crossover, constrained mutation at
a 5 % per-gene rate.

Example:
  >>> cfg = parse_config({"search": {"population_size": 24}, "simulation": {"num_cycles": 2}})
  >>> cfg.search.population_size, cfg.simulation.robot
  (24, 'bioloid-a')
  >>> parse_config({"population_size": 24}).search.population_size  # the flat layout
  24
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

from pydantic import AfterValidator, BaseModel, Field, ValidationError, model_validator

from evogait.balance.config import BalanceConfig
from evogait.balance.law import GAIN_NAMES, MAX_GAIN
from evogait.errors import InputError
from evogait.evaluate.config import MAX_WORKERS, EvaluationConfig  # noqa: F401 (re-exported)
from evogait.evolve import REPRESENTATIONS, STRATEGIES
from evogait.evolve.objectives import OBJECTIVES, ROBUST_ONLY
from evogait.evolve.operators import CROSSOVERS, MUTATIONS, SELECTIONS
from evogait.fitness import MAX_WEIGHT, FitnessConfig  # noqa: F401 (re-exported)
from evogait.gait.base import MAX_PERIOD_S, MIN_PERIOD_S, short_repr
from evogait.gait.original import PHASE_UNITS_PER_CYCLE
from evogait.robot import DEFAULT_ROBOT
from evogait.robot.file import RobotModel
from evogait.robot.params import MAX_MASS_KG, MIN_MASS_KG, MassKg  # noqa: F401 (re-exported)
from evogait.robust.aggregate import RobustConfig
from evogait.robust.config import ADDED_RANGES, RandomiseConfig
from evogait.section import Section
from evogait.sim.config import (  # noqa: F401 (re-exported)
    MAX_CYCLES,
    MAX_SIMULATED_S,
    MIN_SIM_DT,
    DurationS,
    MovingSpeed,
    NumCycles,
    SimulationConfig,
)
from evogait.transfer.calibration import DEFAULT_SPEED_CAP
from evogait.units import TICKS_MAX
from evogait.userfile import load_document

# Domain bounds, declared once: config files and command-line flags go through them
# (those of a simulation and of evaluation live with their sections).
MAX_POPULATION_SIZE = 10_000
"""100x the thesis' 100; one generation is then hours of CPU and a 1.4 GB genome array."""
MAX_GENERATIONS = 100_000
"""Per stage: 100x the thesis' 1000."""
MAX_STAGES = 100
"""Weight-curriculum steps: the thesis' longest has 4."""
MAX_NUM_TIMESTAMPS = 1000
"""Genome columns: 25x the thesis' 40, one per 12 ms of the original's 11.8 s cycle."""
MAX_SEED = 2**63 - 1
"""TOML integers are signed 64-bit; numpy's SeedSequence takes any of them."""
MAX_NAME_CHARS = 64
"""A run name is one path component of runs/<name>-<time>."""
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._+-]*$"
"""Letters, digits and ._+-, starting with a letter or digit: never '..', '/' or NUL."""
MAX_PATH_CHARS = 4096
"""Linux PATH_MAX."""
MAX_CONFIG_BYTES = 1024 * 1024
"""Largest config file read; the longest experiment file is ~2 KB."""

Ticks = Annotated[float, Field(ge=0, le=TICKS_MAX)]
"""A distance in AX-12 ticks, at most the whole servo range."""


def _path_text(value: str) -> str:
    if "\x00" in value:
        raise ValueError("a file name cannot contain NUL")
    return value


def _run_name(value: str) -> str:
    if not re.fullmatch(NAME_PATTERN, value):
        raise ValueError(
            "a run name is one folder name: letters, digits and . _ + -, "
            "starting with a letter or digit"
        )
    return value


def _seconds_per_phase(value: float) -> float:
    period_s = PHASE_UNITS_PER_CYCLE * value  # as original_gait() computes it
    if not MIN_PERIOD_S <= period_s <= MAX_PERIOD_S:
        raise ValueError(
            f"gives a period of {period_s:.6g} s; gaits take {MIN_PERIOD_S}..{MAX_PERIOD_S:g} s "
            f"per cycle ({PHASE_UNITS_PER_CYCLE:g} phase units)"
        )
    return value


PathText = Annotated[
    str, Field(min_length=1, max_length=MAX_PATH_CHARS), AfterValidator(_path_text)
]
"""A file or folder name: no NUL, at most PATH_MAX characters."""
RunName = Annotated[str, Field(min_length=1, max_length=MAX_NAME_CHARS), AfterValidator(_run_name)]


_M = TypeVar("_M", bound=BaseModel)


class InitConfig(Section):
    """``[search.init]``: where generation 0 comes from (thesis 4.1)."""

    source: Literal["gait", "population", "random"] = "gait"
    """'gait': mutated copies of a gait; 'population': an earlier run's final population;
    'random': uniform random matrices within the servo range."""
    gait: PathText = "original"
    """Built-in gait name or gait file, for source 'gait' (and the time base of 'random')."""
    population: PathText | None = None
    """Run directory whose final population seeds this run, for source 'population'."""
    seconds_per_phase: Annotated[float, AfterValidator(_seconds_per_phase)] = 0.86
    """Time base of the built-in original gait in s per phase unit; 13.7 units make a
    cycle, whose period must lie within the period bounds of every gait."""
    mutation_rate: float = Field(0.2, ge=0, le=1)
    """Per-gene mutation rate used to make the initial copies."""


class CMAESConfig(Section):
    """``[search.cmaes]``: CMA-ES (strategy 'cmaes', pycma); ignored by the thesis GA."""

    sigma0: float = Field(0.003, gt=0, le=1)
    """Initial step size as a fraction of the tick range (0.003: about 3 ticks per gene;
    at 0.05, 51 ticks, every sampled gait of the tiny test run fell)."""


class PeriodConfig(Section):
    """``[search.period]``: the time base as a gene (seconds per cycle, ``evolve.timebase``)."""

    evolve: bool = False
    """Search the period with the gait's shape; False: the start gait's period (the thesis)."""
    min_s: float = Field(0.4, ge=MIN_PERIOD_S, le=MAX_PERIOD_S)
    """Shortest period the gene can ask for, in s (a gait is never played faster than its
    joints can follow at the servos' top speed, whatever this says)."""
    max_s: float = Field(12.0, ge=MIN_PERIOD_S, le=MAX_PERIOD_S)
    """Longest period, in s (the original gait: 11.8 s)."""
    speed_cap: int = Field(DEFAULT_SPEED_CAP, ge=1, le=TICKS_MAX)
    """Fastest joint speed a gait may ask for, in AX-12 moving-speed units (0.111 rpm
    each): 300 (3.5 rad/s) is the speed cap `play` and `export` send at most by default
    (hardware/calibration.py), so an evolved gait plays on the robot as it was simulated,
    without lagging behind its table. The servo's own top speed (5.7 rad/s at 11.1 V)
    bounds it too. Raise it with the calibration's ``speed_cap``."""

    @model_validator(mode="after")
    def _check(self) -> PeriodConfig:
        if not self.min_s < self.max_s:
            raise ValueError(f"min_s ({self.min_s:g}) must be below max_s ({self.max_s:g})")
        return self


class OscillatorConfig(Section):
    """``[search.oscillator]``: the oscillator genome (representation 'oscillator')."""

    harmonics: int = Field(2, ge=1, le=4)
    """Harmonics K per joint: offset plus K (amplitude, phase) pairs."""
    symmetric: bool = True
    """Left leg = the right leg mirrored half a cycle later (halves the genome); False:
    every joint its own Fourier series."""
    max_offset_ticks: Ticks = 200.0
    """Largest offset of a joint from the ready pose, ticks (200: 59 degrees)."""
    max_amplitude_ticks: Ticks = 120.0
    """Largest amplitude of one harmonic, ticks (120: 35 degrees)."""
    drive: tuple[int, ...] = Field((), max_length=32, strict=False)
    """Servo IDs driven besides the start gait's (from where it holds them), e.g. the hip
    yaw servos [7, 8] a turn needs; the start gait encodes with them standing still."""


DESCRIPTORS = ("forward_speed", "turn_rate", "lateral_speed")
"""Behaviour descriptors a repertoire can map, each a metric of the rollout (metrics.py:
body-frame forward speed in m/s, turn rate in deg/s, leftward speed in m/s)."""
MAX_CELLS = 100_000
"""Most cells of a repertoire's grid (the archive holds one genome per cell)."""

Range = tuple[float, float]


class RepertoireConfig(Section):
    """``[search.repertoire]``: quality-diversity search (strategy 'repertoire', pyribs):
    a grid over behaviour descriptors, each cell the best gait found for that behaviour."""

    algorithm: Literal["cma_mae", "map_elites"] = "cma_mae"
    """'cma_mae': CMA-MAE (pyribs' EvolutionStrategyEmitter with an improvement ranker over
    an archive with a learning rate); 'map_elites': MAP-Elites (Gaussian variation of
    archive elites)."""
    descriptors: tuple[Literal[DESCRIPTORS], ...] = Field(  # type: ignore[valid-type]
        ("forward_speed", "turn_rate"), min_length=1, max_length=3, strict=False
    )
    """The grid's axes, in order: 'forward_speed', 'turn_rate', 'lateral_speed'."""
    cells: tuple[int, ...] = Field((16, 12), min_length=1, max_length=3, strict=False)
    """Cells per axis, one number per descriptor (each 1..1000)."""
    forward_speed: Range = Field((-0.15, 0.25), strict=False)
    """Range of the forward-speed axis in m/s (negative: backward)."""
    turn_rate: Range = Field((-60.0, 60.0), strict=False)
    """Range of the turn-rate axis in deg/s (positive: left)."""
    lateral_speed: Range = Field((-0.1, 0.1), strict=False)
    """Range of the lateral-speed axis in m/s (positive: left)."""
    num_emitters: int = Field(4, ge=1, le=64)
    """Emitters; they share population_size genomes a generation (the first ones one more
    where it does not divide)."""
    sigma0: float = Field(0.05, gt=0, le=1)
    """Initial step size as a fraction of the gene range."""
    learning_rate: float = Field(0.01, gt=0, le=1)
    """CMA-MAE's archive learning rate alpha (1: CMA-ME; ignored by MAP-Elites)."""
    min_survival: float = Field(1.0, gt=0, le=1)
    """Fraction of the K variants (nominal: the one rollout) a gait must stay up on to
    enter a cell; a gait below it fails the cell."""
    power_scale_w: float = Field(5.0, gt=0, le=1000)
    """Objective inside a cell: survival / (1 + mean servo power / power_scale_w)."""
    seeds: tuple[PathText, ...] = Field((), max_length=64, strict=False)
    """Gaits (files or built-in names) the emitters start from besides the start gait."""

    @model_validator(mode="after")
    def _check(self) -> RepertoireConfig:
        twice = sorted({d for d in self.descriptors if self.descriptors.count(d) > 1})
        if twice:
            raise ValueError(f"descriptors: {', '.join(twice)} given more than once")
        if len(self.cells) != len(self.descriptors):
            raise ValueError(
                f"cells: {len(self.cells)} numbers for {len(self.descriptors)} descriptors"
            )
        if any(not 1 <= c <= 1000 for c in self.cells):
            raise ValueError("cells: each axis has 1..1000 cells")
        total = 1
        for c in self.cells:
            total *= c
        if total > MAX_CELLS:
            raise ValueError(f"cells: {total} cells in all, at most {MAX_CELLS}")
        for name in DESCRIPTORS:
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"{name}: a range [low, high] with low < high, got {lo}, {hi}")
            if max(abs(lo), abs(hi)) > (1000.0 if name == "turn_rate" else 10.0):
                raise ValueError(f"{name}: [{lo:g}, {hi:g}] is beyond any walk")
        return self

    def ranges(self) -> list[Range]:
        """The (low, high) of each descriptor, in order."""
        return [getattr(self, d) for d in self.descriptors]


class NSGA2Config(Section):
    """``[search.nsga2]``: NSGA-II (strategy 'nsga2'); ignored by the other strategies."""

    # Not strict: a list (JSON, TOML) is the normal form of the tuple.
    objectives: tuple[Literal[tuple(OBJECTIVES)], ...] = Field(  # type: ignore[valid-type]
        ("dx", "heading", "energy"), min_length=2, max_length=len(OBJECTIVES), strict=False
    )
    """Objectives traded off (keys of evolve.objectives.OBJECTIVES, each with a fixed
    direction): e.g. 'dx', 'speed', 'straightness', 'heading', 'energy', 'abs', 'fall',
    'survival' (robust runs only), 'fitness'."""
    falls: Literal["constraint", "objective"] = "constraint"
    """'constraint': a gait that fell ranks behind all that did not (by fall share, then
    fall time); 'objective': falls count only through objectives such as 'fall'."""
    variation: Literal["thesis", "sbx"] = "thesis"
    """'thesis': the [search] crossover and mutation (thesis 4.4-4.5); 'sbx': pymoo's
    simulated binary crossover and polynomial mutation at [search] mutation_rate."""
    sbx_eta: float = Field(15.0, gt=0, le=100)
    """Distribution index of SBX (variation 'sbx'): larger, children nearer their parents."""
    pm_eta: float = Field(20.0, gt=0, le=100)
    """Distribution index of polynomial mutation (variation 'sbx')."""

    @model_validator(mode="after")
    def _check(self) -> NSGA2Config:
        twice = sorted({o for o in self.objectives if self.objectives.count(o) > 1})
        if twice:
            raise ValueError(f"objectives: {', '.join(twice)} given more than once")
        return self


class SearchConfig(Section):
    """``[search]``: the strategy, its genome representation and the GA's operators."""

    strategy: Literal[tuple(STRATEGIES)] = "thesis_ga"  # type: ignore[valid-type]
    """Search strategy (a key of evolve.STRATEGIES): 'thesis_ga', the thesis' GA;
    'cmaes', CMA-ES (pycma) from the start gait, its population population_size;
    'nsga2', NSGA-II over the objectives of [search.nsga2]; 'repertoire', quality
    diversity over the behaviour grid of [search.repertoire]."""
    representation: Literal[tuple(REPRESENTATIONS)] = "matrix"  # type: ignore[valid-type]
    """Genome representation (a key of evolve.REPRESENTATIONS): 'matrix', motors x
    timestamps in AX-12 ticks (thesis eq. 3.3); 'oscillator', per joint an offset and
    harmonics about the ready pose, left/right mirrored (``[search.oscillator]``);
    'gains', the four gyro balance gains alone for the fixed start gait (``[balance]``
    played on, its gains the start; ``evolve.balance_genes``)."""
    population_size: int = Field(100, ge=2, le=MAX_POPULATION_SIZE)
    """Individuals per generation (thesis: 100)."""
    num_elites: int = Field(10, ge=0)
    """Best individuals copied unchanged into the next generation (thesis: 10)."""
    selection: Literal[SELECTIONS] = "tournament"  # type: ignore[valid-type]
    """'tournament': fittest of a random group, twice per child (final thesis version);
    'group_winners': the winners of num_groups groups breed at random (iteration 1)."""
    tournament_size: int = Field(10, ge=1)
    """Group size of a tournament, or number of groups for 'group_winners' (thesis: 10)."""
    crossover: Literal[tuple(CROSSOVERS)] = "constrained"  # type: ignore[valid-type]
    """Uniform crossover per gene; 'constrained' keeps second-parent genes within the
    main parent's range of motion (fig. 4.4)."""
    crossover_min_range: Ticks = 2.0
    """Smallest half-width of that range in ticks (so plateaus can still change)."""
    mutation: Literal[tuple(MUTATIONS)] = "constrained"  # type: ignore[valid-type]
    """Gaussian single-gene, group (neighbours k/3) or constrained mutation (thesis 4.5)."""
    mutation_rate: float = Field(0.05, ge=0, le=1)
    """Per-gene mutation probability (thesis: 5-10 %)."""
    mutation_sigma: Ticks = 10.0
    """Step scale of single/group mutation in ticks."""
    mutation_min_step: Ticks = 2.0
    """Smallest average change used by constrained mutation, ticks."""
    closure_strength: float = Field(0.0, ge=0, le=1)
    """Cycle-closure guidance: fraction of the first/last-timestamp gap closed per child."""
    num_timestamps: int = Field(40, ge=3, le=MAX_NUM_TIMESTAMPS)
    """Columns of the genome matrix (motors x timestamps)."""
    keep_start: bool = True
    """Evaluate each stage's start gait once and keep it as the stage's best until a
    candidate beats it (False, the thesis: the start gait itself is never evaluated)."""
    init: InitConfig = InitConfig()
    cmaes: CMAESConfig = CMAESConfig()
    period: PeriodConfig = PeriodConfig()
    oscillator: OscillatorConfig = OscillatorConfig()
    nsga2: NSGA2Config = NSGA2Config()
    repertoire: RepertoireConfig = RepertoireConfig()

    @model_validator(mode="after")
    def _check(self) -> SearchConfig:
        rep = self.repertoire
        least = 2 if rep.algorithm == "cma_mae" else 1  # CMA-ES updates from >= 2 samples
        if self.strategy == "repertoire" and self.population_size < least * rep.num_emitters:
            raise ValueError(
                f"population_size ({self.population_size}) gives the "
                f"repertoire.num_emitters ({rep.num_emitters}) fewer than {least} genome(s) "
                "each a generation"
            )
        ga = self.strategy == "thesis_ga"  # the GA's operators decide nothing for CMA-ES
        if ga and self.num_elites >= self.population_size:
            raise ValueError(
                f"num_elites ({self.num_elites}) must be smaller than population_size "
                f"({self.population_size})"
            )
        if ga and self.tournament_size > self.population_size:
            raise ValueError(
                f"tournament_size ({self.tournament_size}) is larger than population_size "
                f"({self.population_size})"
            )
        if self.init.source == "population" and not self.init.population:
            raise ValueError("init.population must name a run directory for source 'population'")
        return self


class RunBalanceConfig(BalanceConfig):
    """``[balance]`` of a run: the law every rollout plays (nominal and robust variants,
    on the CPU backends; warp refuses it), and whether its gains evolve.

    With ``evolve`` the four gains (``balance.law.GAIN_NAMES``) are genes appended to the
    representation's genome (``evolve.balance_genes``), each in 0..``gain_max`` ticks per
    count, starting from this section's gains; the best gait files carry the evolved
    gains as ``meta.balance``. ``search.representation = "gains"`` tunes the four gains
    alone for the fixed start gait (with strategy 'cmaes'), in the same range; such a run
    plays balance whatever ``enabled`` says (its genomes are gains).
    """

    evolve: bool = False
    """Append the four gains to the genome (needs ``enabled``)."""
    gain_max: float = Field(0.5, gt=0, le=MAX_GAIN)
    """Largest evolved or tuned gain in ticks per count: each gain gene maps linearly
    from 0..1023 onto 0..gain_max (0.5: the hand-picked set that falls on most variants)."""

    def law(self, enabled: bool | None = None) -> BalanceConfig:
        """The law's settings alone (what a gait file's ``meta.balance`` holds);
        ``enabled`` given: with it instead of this section's."""
        data = {k: getattr(self, k) for k in BalanceConfig.model_fields}
        if enabled is not None:
            data["enabled"] = enabled
        return BalanceConfig.model_validate(data)


class LoggingConfig(Section):
    """``[logging]``: where a run's rows go besides ``metrics.jsonl`` (never a result).

    ``metrics.jsonl`` is always written and stays the reference; these are extra views.
    """

    tensorboard: bool = False
    """Also write each generation's row and each stage best's figure as TensorBoard
    events into RUN/tensorboard/ (tensorboardX; ``tensorboard --logdir`` shows them)."""


class StageConfig(Section):
    """``[[stages]]``: one step of the weight curriculum; each starts from the previous
    stage's final population."""

    mass_kg: MassKg
    """Total robot mass for this stage, in kg."""
    generations: int = Field(ge=1, le=MAX_GENERATIONS)
    """Generations in this stage (generation 0 is the evaluated initial population)."""


class RunConfig(Section):
    """Everything that decides an evolution run; the seed is its only randomness."""

    name: RunName = "run"
    """Label of the run, also its folder name runs/<name>-<time>."""
    seed: int = Field(0, ge=0, le=MAX_SEED)
    """Root seed: generation g of stage s draws from default_rng([seed, s, g])."""
    search: SearchConfig = SearchConfig()
    simulation: SimulationConfig = SimulationConfig()
    fitness: FitnessConfig = FitnessConfig()
    evaluation: EvaluationConfig = EvaluationConfig()
    robust: RobustConfig = RobustConfig()
    randomise: RandomiseConfig = RandomiseConfig()
    balance: RunBalanceConfig = RunBalanceConfig()
    logging: LoggingConfig = LoggingConfig()
    # Not strict: a list (JSON, TOML) is the normal form of the tuple.
    stages: tuple[StageConfig, ...] = Field(
        (StageConfig(mass_kg=0.58, generations=1000),),
        min_length=1,
        max_length=MAX_STAGES,
        strict=False,
    )
    """Weight curriculum, e.g. 0.58 -> 1.3 -> 1.5 -> 1.7 kg."""

    @model_validator(mode="after")
    def _check(self) -> RunConfig:
        self._check_balance()
        robust_only = [o for o in self.search.nsga2.objectives if o in ROBUST_ONLY]
        if self.search.strategy == "nsga2" and robust_only and not self.robust.trials:
            raise ValueError(
                f"search.nsga2.objectives: {robust_only[0]!r} needs robust evaluation "
                "(robust.trials > 0)"
            )
        if self.robust.trials:
            # Every variant of every stage must be a robot that can exist.
            lo, hi = self.randomise.mass_scale
            for st in self.stages:
                for scale in (lo, hi):
                    if not MIN_MASS_KG <= st.mass_kg * scale <= MAX_MASS_KG:
                        raise ValueError(
                            f"randomise.mass_scale {scale:g} of the {st.mass_kg:g} kg stage "
                            f"gives {st.mass_kg * scale:.6g} kg; robots weigh "
                            f"{MIN_MASS_KG:g}..{MAX_MASS_KG:g} kg"
                        )
        return self

    def _check_balance(self) -> None:
        bal, search = self.balance, self.search
        tunes = search.representation == "gains"  # plays balance whatever `enabled` says
        if bal.evolve and not bal.enabled:
            raise ValueError("balance.evolve needs balance.enabled = true")
        if bal.evolve and tunes:
            raise ValueError(
                "balance.evolve: representation 'gains' evolves the gains already; leave it off"
            )
        if tunes and search.period.evolve:
            raise ValueError("search.period.evolve: representation 'gains' plays a fixed gait")
        if not (bal.enabled or tunes):
            return
        if self.simulation.servo != "measured":
            raise ValueError(
                "balance.enabled needs simulation.servo 'measured' (a controller with a "
                "control period)"
            )
        if self.evaluation.backend == "warp":
            raise ValueError(
                "balance.enabled: the warp backend plays open loop only; use threads, "
                "processes or ray"
            )
        if bal.evolve or tunes:
            for name, g in zip(GAIN_NAMES, bal.gains(), strict=True):
                if not 0 <= g <= bal.gain_max:
                    raise ValueError(
                        f"balance.{name} {g:g} is outside the evolved range "
                        f"0..{bal.gain_max:g} (balance.gain_max)"
                    )


SECTIONS: dict[str, type[Section]] = {
    "search": SearchConfig,
    "simulation": SimulationConfig,
    "evaluation": EvaluationConfig,
}
"""Sections whose fields the flat layout held at the top level."""
SECTION_OF: dict[str, str] = {key: name for name, m in SECTIONS.items() for key in m.model_fields}
"""Flat field name -> its section, e.g. 'population_size' -> 'search'."""
EXECUTION_SECTION = "evaluation"
"""The section that decides where a run is evaluated, never its result."""
ADDED_FIELDS: dict[str, Any] = {
    "strategy": "thesis_ga",
    "representation": "matrix",
    "robot": DEFAULT_ROBOT,
}
"""Fields added after evogait 0.2's flat config.json layout, with the value its runs used."""
OLD_SERVO = "formula"
"""The servo model of run directories written before ``simulation.servo`` existed."""
OLD_KEEP_START = False
"""``search.keep_start`` of run directories written before it existed: the thesis GA,
which never evaluated its start gait."""
OFF_SECTIONS: dict[str, type[Section]] = {"robust": RobustConfig, "randomise": RandomiseConfig}
"""Sections added after runs were written without them: robust evaluation and its ranges,
off (trials 0) when absent, as those runs were."""
OFF_BALANCE = RunBalanceConfig()
"""``[balance]`` of runs written before the gyro: off, as those runs played (and its
gains not evolved: ``evolve`` and ``gain_max`` came later, added to a ``[balance]``
written without them)."""
OFF_LOGGING = LoggingConfig()
"""``[logging]`` of runs written before it: ``metrics.jsonl`` only, as those runs logged."""


class ConfigError(InputError, ValueError):
    """A config that cannot be used; the message is one line naming the key."""


def _loc(parts: tuple[Any, ...]) -> str:
    """('stages', 0, 'mass_kg') -> 'stages[0].mass_kg'."""
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else f".{part}" if text else str(part)
    return text


def _label(loc: str, labels: Mapping[str, str]) -> str:
    """``loc`` with its longest labelled prefix replaced ('search.init.gait' -> 'init.gait').

    A label's list indices are written [*] and stand for any index.
    """
    for key in sorted(labels, key=len, reverse=True):
        pattern = re.escape(key).replace(re.escape("[*]"), r"\[\d+\]")
        m = re.match(pattern + r"(?=$|[.\[])", loc)
        if m:
            return labels[key] + loc[m.end() :]
    return loc


def _whole_section(err: Any) -> bool:
    """An error of a section's own check (e.g. num_elites vs population_size): the input
    is the whole section, not worth repeating."""
    return err["type"] == "value_error" and isinstance(err.get("input"), Mapping)


def _one_line(exc: ValidationError, source: str, labels: Mapping[str, str] | None = None) -> str:
    err = exc.errors(include_url=False)[0]
    loc = _label(_loc(err["loc"]), labels or {})
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif err["loc"] and err["type"] != "missing" and not _whole_section(err):
        msg += f", got {short_repr(err.get('input'))}"
    return f"{source}: {loc}: {msg}".replace("\n", " ") if loc else f"{source}: {msg}"


def is_flat(data: Any) -> bool:
    """Whether a config mapping holds section fields at the top level (evogait <= 0.2)."""
    return isinstance(data, Mapping) and any(key in SECTION_OF for key in data)


def _sectioned(data: Any, source: str) -> tuple[Any, dict[str, str]]:
    """A config mapping with each top-level section field moved into its section.

    Returns:
      (the mapping, {new key path: key as written}) so that errors name the key the
      file holds. A field given both at the top level and in its section is an error.
    """
    if not is_flat(data):
        return data, {}
    out = {k: v for k, v in data.items() if k not in SECTION_OF}
    labels = {}
    for key, value in data.items():
        section = SECTION_OF.get(key)
        if section is None:
            continue
        held = out.get(section, {})
        if not isinstance(held, Mapping):
            out[key] = value  # validation names the section that is not a table
            continue
        if key in held:
            raise ConfigError(f"{source}: {key}: given both at the top level and in [{section}]")
        out[section] = {**held, key: value}
        labels[f"{section}.{key}"] = key
    return out, labels


def migrate_config(data: Mapping[str, Any]) -> dict[str, Any]:
    """A config.json mapping in today's sectioned layout.

    The flat layout of evogait <= 0.2 gets what it left implicit, with the value its runs
    used (``ADDED_FIELDS``), and each field moved into its section. Either layout
    without ``robust`` gets it switched off (``OFF_SECTIONS``, what such runs did), and
    then the default ``randomise`` ranges, which decide nothing when it is off; a
    robust run without its ranges stays without them (``missing_fields`` names them).
    A ``[simulation]`` without ``model`` (before robot files) gets it empty: the plain
    robot, which is what such runs simulated, and without ``duration_s`` plays its
    cycles. A thesis-GA ``[search]`` without ``cmaes``
    (before CMA-ES) gets its defaults, which that strategy never reads; likewise any
    other strategy's ``[search]`` without ``nsga2`` (before NSGA-II) or ``repertoire``
    (before the repertoire), and an oscillator without ``drive`` drives no more servos
    than its start gait's. One without
    ``period`` (before the period gene) gets a fixed period and the oscillator defaults,
    which a matrix run never reads; one without ``keep_start`` never evaluated its start
    gait (``OLD_KEEP_START``). A ``[fitness]`` without ``heading`` weighs it 0, and one
    without ``direction`` rewards walking forward; an
    ``[evaluation]`` without ``device`` (before the warp backend) gets none, and a
    config without ``balance`` (before the gyro) gets it off (``OFF_BALANCE``), and one
    without ``logging`` logs to ``metrics.jsonl`` only (``OFF_LOGGING``).
    The run's digest stays that of the file as written (``rundir.config_sha256`` of the
    raw mapping).
    """
    out = _sectioned({**ADDED_FIELDS, **data}, "config.json")[0] if is_flat(data) else dict(data)
    sim = out.get("simulation")
    if isinstance(sim, Mapping) and "servo" not in sim:
        out["simulation"] = sim = {**sim, "servo": OLD_SERVO}
    if isinstance(sim, Mapping) and "model" not in sim:
        # Runs before robot files simulated the plain robot: no overrides.
        out["simulation"] = sim = {**sim, "model": RobotModel().model_dump(mode="json")}
    if isinstance(sim, Mapping) and "duration_s" not in sim:
        # Runs before timed scenarios played their cycles.
        out["simulation"] = {**sim, "duration_s": None}
    search = out.get("search")
    if isinstance(search, Mapping) and "cmaes" not in search and search.get("strategy") != "cmaes":
        # Runs before CMA-ES: [search.cmaes] decides nothing for the thesis GA.
        out["search"] = search = {**search, "cmaes": CMAESConfig().model_dump(mode="json")}
    if isinstance(search, Mapping) and "period" not in search:
        # Runs before the period gene played their start gait's period; they were all
        # matrix runs, which never read [search.oscillator].
        out["search"] = search = {
            **search,
            "period": PeriodConfig().model_dump(mode="json"),
            "oscillator": OscillatorConfig().model_dump(mode="json"),
        }
    if isinstance(search, Mapping) and "nsga2" not in search and search.get("strategy") != "nsga2":
        # Runs before NSGA-II: [search.nsga2] decides nothing for the other strategies.
        out["search"] = search = {**search, "nsga2": NSGA2Config().model_dump(mode="json")}
    if (
        isinstance(search, Mapping)
        and "repertoire" not in search
        and search.get("strategy") != "repertoire"
    ):
        # Runs before the repertoire: [search.repertoire] decides nothing for the others.
        out["search"] = search = {
            **search,
            "repertoire": RepertoireConfig().model_dump(mode="json"),
        }
    osc = search.get("oscillator") if isinstance(search, Mapping) else None
    if isinstance(osc, Mapping) and "drive" not in osc:
        # Runs before `drive` drove their start gait's servos only.
        out["search"] = search = {**search, "oscillator": {**osc, "drive": []}}
    if isinstance(search, Mapping) and "keep_start" not in search:
        # Runs before keep_start never evaluated their start gait.
        out["search"] = {**search, "keep_start": OLD_KEEP_START}
    fit = out.get("fitness")
    if isinstance(fit, Mapping) and "heading" not in fit:
        # Runs before the heading weight did not weigh the heading.
        out["fitness"] = fit = {**fit, "heading": 0.0}
    if isinstance(fit, Mapping) and "direction" not in fit:
        # Runs before the direction rewarded walking forward.
        out["fitness"] = {**fit, "direction": "forward"}
    ranges = out.get("randomise")
    if isinstance(ranges, Mapping):
        out["randomise"] = {**{k: list(v) for k, v in ADDED_RANGES.items()}, **ranges}
    ev = out.get("evaluation")
    if isinstance(ev, Mapping) and "device" not in ev:
        # Runs before the warp backend ran on the CPU: no Warp device.
        out["evaluation"] = {**ev, "device": None}
    off = OFF_BALANCE.model_dump(mode="json")
    bal = out.get("balance")
    if bal is None:
        out["balance"] = off
    elif isinstance(bal, Mapping):
        out["balance"] = {"evolve": off["evolve"], "gain_max": off["gain_max"], **bal}
    if "logging" not in out:
        out["logging"] = OFF_LOGGING.model_dump(mode="json")
    if "robust" not in out:
        out["robust"] = OFF_SECTIONS["robust"]().model_dump(mode="json")
        if "randomise" not in out:
            out["randomise"] = OFF_SECTIONS["randomise"]().model_dump(mode="json")
    return out


def _submodel(model: type[BaseModel], key: str) -> type[BaseModel] | None:
    """The model of a field that is a section (or init), else None."""
    sub = model.model_fields[key].annotation
    return sub if isinstance(sub, type) and issubclass(sub, BaseModel) else None


def missing_fields(data: Mapping[str, Any]) -> list[str]:
    """Key paths of result-deciding fields a sectioned config mapping lacks.

    Every field but the ``evaluation`` section's (where a run is evaluated never changes
    its result); e.g. ['simulation.sim_dt'] for a config.json written before sim_dt.
    The ``randomise`` ranges count only when ``robust.trials`` is not 0.
    """
    robust = data.get("robust")
    robust_on = not isinstance(robust, Mapping) or robust.get("trials", 0) != 0

    def walk(model: type[BaseModel], node: Mapping[str, Any], prefix: str) -> list[str]:
        out = []
        for key in model.model_fields:
            sub = _submodel(model, key)
            if sub is EvaluationConfig or (sub is RandomiseConfig and not robust_on):
                continue
            if key not in node:
                out.append(prefix + key)
            elif sub is not None and isinstance(node[key], Mapping):
                out += walk(sub, node[key], f"{prefix}{key}.")
        return out

    return walk(RunConfig, data, "")


def parse_config(
    data: Any, source: str = "config", labels: Mapping[str, str] | None = None
) -> RunConfig:
    """Validate a config mapping (sectioned, or flat as evogait <= 0.2 wrote it).

    Args:
      data: the config as plain data (parsed TOML/JSON, or model_dump output).
      source: what to call the config in messages (a file name, "command line").
      labels: names to show instead of key paths, e.g.
        {"search.population_size": "--population"}; list indices are written [*].

    Returns:
      The validated, frozen RunConfig; ConfigError with one line naming the key (as
      the mapping spells it) if it is invalid.
    """
    labels = labels or {}
    data, moved = _sectioned(data, source)
    # A moved key is named as written, or by the label given for that spelling.
    names = {path: labels.get(written, written) for path, written in moved.items()}
    return validate_section(RunConfig, data, source, {**names, **labels})


def _path(key: str) -> list[str]:
    """Key path of a config field: 'population_size' -> ['search', 'population_size']."""
    parts = key.split(".") if "." in key else [*filter(None, [SECTION_OF.get(key)]), key]
    model: type[BaseModel] | None = RunConfig
    for part in parts:
        if model is None or part not in model.model_fields:
            raise ValueError(f"not a config field: {key!r}")
        model = _submodel(model, part)
    return parts


def with_overrides(
    cfg: RunConfig,
    overrides: Mapping[str, Any],
    source: str = "command line",
    flags: Mapping[str, str] | None = None,
) -> RunConfig:
    """``cfg`` with command-line values, through the same validation as a config file.

    Args:
      cfg: the config the flags change (a file's, or QUICK).
      overrides: field name (e.g. 'population_size', found in its section) or key path
        ('fitness.abs'), or 'generations' (every stage's) -> value; None means the flag
        was not given.
      source: what to call the config in messages.
      flags: how a key's flag is spelt when it is not '--' + its field name in
        kebab-case, e.g. {"population_size": "--population"}; errors name the flag.

    Returns:
      The validated RunConfig; ConfigError (one line naming the flag) if it is invalid.
    """
    data = cfg.model_dump(mode="json")
    labels = {}
    for key, value in overrides.items():
        if value is None:
            continue
        flag = (flags or {}).get(key, "--" + key.rsplit(".", 1)[-1].replace("_", "-"))
        if key == "generations":
            data["stages"] = [{**st, "generations": value} for st in data["stages"]]
            labels["stages[*].generations"] = flag
            continue
        *parents, leaf = _path(key)
        node = data
        for part in parents:
            node = node[part]
        node[leaf] = value
        labels[".".join([*parents, leaf])] = flag
    return parse_config(data, source, labels)


def validate_section(
    model: type[_M], data: Any, source: str, labels: Mapping[str, str] | None = None
) -> _M:
    """``model`` validated from ``data``, else one ConfigError line naming ``source``.

    Args:
      model: the pydantic section (``RunConfig``, ``FitnessConfig``, ``SimulateOptions``).
      data: the table, as a config file or the command line gives it.
      source: what to name in the message (a file, "command line", an environment).
      labels: dotted field name -> what the user called it (a flag), if not the field.

    Returns:
      The validated section.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_one_line(exc, source, labels)) from None


def load_config(path: str | Path) -> RunConfig:
    """Read a TOML (or, for a .json name, JSON) config file of at most MAX_CONFIG_BYTES.

    Raises ConfigError with one line for a missing, unreadable, oversized, non-UTF-8,
    malformed or invalid file.
    """
    p = Path(path)
    data = load_document(p, "config", MAX_CONFIG_BYTES, ConfigError)  # the one bounded reader
    return parse_config(data, str(p))


class SimulateOptions(Section):
    """Command-line robot options of ``evogait model`` and ``simulate``, bounded like a run."""

    mass_kg: MassKg | None = None
    """Total robot mass in kg; None: a preset."""
    num_cycles: NumCycles = 5
    """Gait cycles to play."""
    moving_speed: MovingSpeed = 0
    """AX-12 moving-speed register of every servo."""
    duration_s: DurationS | None = None
    """Fixed simulated time in s (``simulate --duration``); None: the cycles."""


def parse_options(data: Any, labels: Mapping[str, str] | None = None) -> SimulateOptions:
    """Validate command-line options of model/simulate; ConfigError naming the flag."""
    return validate_section(SimulateOptions, data, "command line", labels)


# The README's main job: a short evolution on the light model that finishes in minutes
# on a 2-core laptop and beats the original gait.
QUICK = RunConfig(
    name="quick",
    search=SearchConfig(population_size=24, num_elites=3, tournament_size=4),
    fitness=FitnessConfig(abs=0.0),
    stages=(StageConfig(mass_kg=0.58, generations=20),),
)
