"""``[search]`` of a run config: the strategy, its genome representation, the GA's operators
and the subtables ``[search.init]``, ``[search.cmaes]``, ``[search.period]``,
``[search.oscillator]`` and ``[search.nsga2]`` (``[search.repertoire]``:
``repertoire_config``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, Field, model_validator

from evogait.evolve import REPRESENTATIONS, STRATEGIES
from evogait.evolve.config_bounds import MAX_NUM_TIMESTAMPS, MAX_POPULATION_SIZE, PathText, Ticks
from evogait.evolve.objectives import OBJECTIVES
from evogait.evolve.operators import CROSSOVERS, MUTATIONS, SELECTIONS
from evogait.evolve.repertoire_config import RepertoireConfig
from evogait.gait.base import MAX_PERIOD_S, MIN_PERIOD_S
from evogait.gait.original import PHASE_UNITS_PER_CYCLE
from evogait.section import Section
from evogait.transfer.calibration import DEFAULT_SPEED_CAP
from evogait.units import TICKS_MAX


def _seconds_per_phase(value: float) -> float:
    period_s = PHASE_UNITS_PER_CYCLE * value  # as original_gait() computes it
    if not MIN_PERIOD_S <= period_s <= MAX_PERIOD_S:
        raise ValueError(
            f"gives a period of {period_s:.6g} s; gaits take {MIN_PERIOD_S}..{MAX_PERIOD_S:g} s "
            f"per cycle ({PHASE_UNITS_PER_CYCLE:g} phase units)"
        )
    return value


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
    each): by default ``DEFAULT_SPEED_CAP``, 400 (4.65 rad/s), the speed cap `play` and
    `export` send at most by default (transfer/calibration.py), so an evolved gait plays
    on the robot as it was simulated, without lagging behind its table. The servo's own
    top speed (5.7 rad/s at 11.1 V) bounds it too. Raise it with the calibration's
    ``speed_cap``. A run keeps the cap it ran with (its config.json holds it); the
    experiments that made the built-in gaits set 300, the default they ran with."""
    whole_ms_waits: bool = True
    """Keep the period gene's speed bound below the cap by the whole-millisecond waits as
    well: `play` and `export` send a row every step of about 24 ms but wait whole
    milliseconds, so a servo may get one millisecond less than its step to cover it (up
    to 24/23 of the speed the step asks). True: the bound is ``speed_cap`` x 23/24, less
    one tick per step, so no row of an evolved gait needs more than ``speed_cap``; False
    (runs written before this field): one tick per step only, as those runs searched."""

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
