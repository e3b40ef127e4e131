"""Problems: how genomes become gaits, and the evaluation task that scores them.

A problem pairs a gait representation (genome <-> gait) with the scenario settings of a
run. Its ``decode`` is a picklable function object, so evaluation backends receive it
inside the ``EvalSpec`` and never import the search. ``evolve.REPRESENTATIONS`` lists
the genome representations (today the thesis' tick matrix; Fourier coefficients,
oscillator parameters or a time base would join it there).

Example:
  >>> from evogait.gait import original_gait
  >>> problem = TickMatrix(original_gait(), num_timestamps=40)
  >>> genome = problem.encode(original_gait())
  >>> genome.shape, problem.decode(genome).units
  ((10, 40), 'ax12')
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from evogait import units
from evogait.evaluate import EvalSpec
from evogait.evolve.tick_genome import TICK_HI, TICK_LO, gait_of, genome_of, with_driven
from evogait.evolve.timebase import TimeBase, servo_speed_rad_s
from evogait.gait import Gait, GaitFileError, MatrixGait, load_gait, original_gait
from evogait.robot import get_robot
from evogait.transfer.playback import DEFAULT_STEP_MS

if TYPE_CHECKING:
    from evogait.evolve.config import RunConfig


def start_gait(cfg: RunConfig) -> Gait:
    """The run's start gait (``search.init``) on the run's robot (``simulation.robot``).

    The built-in original gait, or a gait file, relabelled to the run's robot; a gait
    written for a robot whose servos differ is refused.

    Raises:
      GaitFileError (one line) for a bad gait file or a robot it cannot drive.
    """
    init = cfg.search.init
    gait = (
        original_gait(seconds_per_phase=init.seconds_per_phase)
        if init.gait == "original"
        else load_gait(init.gait)
    )
    robot = get_robot(cfg.simulation.robot)
    if gait.robot == robot.name:
        return gait
    if not gait.spec.shares_servos(robot):
        raise GaitFileError(
            f"{init.gait}: a gait for {gait.robot}, whose servos differ from {robot.name}'s"
        )
    return replace(gait, robot=robot.name)


@dataclass(frozen=True)
class TickMatrixDecoder:
    """Picklable ``decode_fn``: genome (M, T) in ticks -> the template's matrix gait;
    with a time base, genome (M + 1, T) whose last row's mean is the period gene."""

    template: Gait
    timebase: TimeBase | None = None

    def __call__(self, genome: np.ndarray) -> MatrixGait:
        if self.timebase is None:
            return gait_of(genome, self.template)
        gait = gait_of(genome[:-1], self.template)
        return self.timebase.played(gait, self.timebase.period_of(float(genome[-1].mean())))


@dataclass(frozen=True)
class TickMatrix:
    """The thesis' representation (eq. 3.3): an (M, T) matrix of AX-12 ticks.

    With a time base (``[search.period] evolve``) the genome gains a row: the period gene
    repeated T times, whose mean is decoded (the thesis' operators then act on it as on
    any row: crossover mixes tempos, mutation nudges them)."""

    template: Gait
    """Gait whose motors, hold pose and period every genome uses."""
    num_timestamps: int = 40
    """Genome columns T."""
    timebase: TimeBase | None = None
    """The period gene's range; None: the template's period (the thesis)."""

    name = "matrix"
    lo, hi = TICK_LO, TICK_HI
    """Gene bounds: the AX-12's whole range in ticks."""

    @property
    def genome_shape(self) -> tuple[int, int]:
        extra = 0 if self.timebase is None else 1
        return (len(self.template.motor_ids) + extra, self.num_timestamps)

    def encode(self, gait: Gait) -> np.ndarray:
        """Genome of a gait (sampled at ``num_timestamps``), its rows in the template's
        servo order; servos the template drives and the gait does not stand still where
        the gait holds them (``tick_genome.with_driven``).

        Raises ValueError if ``gait`` drives a servo the template does not."""
        if tuple(gait.motor_ids) != tuple(self.template.motor_ids):
            gait = with_driven(gait, tuple(self.template.motor_ids))
        genome = genome_of(gait, self.num_timestamps)
        if self.timebase is None:
            return genome
        row = np.full((1, self.num_timestamps), self.timebase.gene_of(gait.period_s))
        return np.vstack([genome, row])

    @property
    def decode(self) -> TickMatrixDecoder:
        """The picklable genome -> gait function."""
        return TickMatrixDecoder(self.template, self.timebase)


def run_timebase(cfg: RunConfig) -> TimeBase | None:
    """The run's period gene (``[search.period]``), bounded by the lower of its servo's top
    speed and ``speed_cap``, less ``ROUNDING``; None when the period does not evolve."""
    period = cfg.search.period
    if not period.evolve:
        return None
    from evogait.sim.scenario import Scenario

    sim = cfg.simulation
    scenario = Scenario.for_robot(
        cfg.stages[0].mass_kg,
        robot=sim.robot,
        moving_speed=sim.moving_speed,
        servo=sim.servo,
        model=sim.model.overrides,
    )
    servo = scenario.robot.servo
    cap = replace(servo, moving_speed=period.speed_cap).speed_limit_rad_s
    if period.whole_ms_waits:  # a row's wait may be 1 ms shorter than its step
        cap *= WAIT_MARGIN
    return TimeBase(period.min_s, period.max_s, min(servo_speed_rad_s(servo), cap) - ROUNDING)


ROUNDING = units.RAD_PER_TICK / ((DEFAULT_STEP_MS - 1) / 1000.0)
"""Speed headroom in rad/s for whole-tick goals: ``play`` and ``export`` send integer goals
every ~24 ms (23-24 ms steps), so rounding can add one tick per step to the speed a
servo needs (0.22 rad/s); the period gene keeps that much below the cap, so no step of
an evolved gait needs more than ``speed_cap``."""
WAIT_MARGIN = (DEFAULT_STEP_MS - 1) / DEFAULT_STEP_MS
"""Share of the cap the period gene may use with ``[search.period] whole_ms_waits``: rows
of a step s (23.3-24.7 ms for periods from 0.4 s) wait floor(s) or ceil(s) whole ms, so a
servo may get 23 ms for a 23.9 ms step, up to 24/23 of the speed the step asks."""


def make_run_problem(cfg: RunConfig, template: Gait):
    """The problem of a run: ``search.representation`` over its start gait, with its time
    base and representation settings; with ``[balance] evolve`` the four gain genes
    appended (``balance_genes.WithGains``); representation 'gains': the gains alone
    (``balance_genes.FixedGait``)."""
    from evogait.evolve import make_problem

    search = cfg.search
    options = {"timebase": run_timebase(cfg)}
    if search.representation == "matrix":
        options["num_timestamps"] = search.num_timestamps
    elif search.representation == "oscillator":
        osc = search.oscillator
        options.update(
            harmonics=osc.harmonics,
            symmetric=osc.symmetric,
            max_offset=osc.max_offset_ticks,
            max_amplitude=osc.max_amplitude_ticks,
            drive=tuple(osc.drive),
        )
    if search.representation == "gains":  # the four gains alone, over the fixed gait
        return make_problem(
            "gains", template, balance=run_balance(cfg), gain_max=cfg.balance.gain_max,
            timebase=options["timebase"],
        )  # fmt: skip
    problem = make_problem(search.representation, template, **options)
    if cfg.balance.evolve:  # the gains as four more genes (evolve.balance_genes)
        from evogait.evolve.balance_genes import WithGains

        problem = WithGains(problem, cfg.balance.law(), cfg.balance.gain_max)
    return problem


def run_eval_spec(
    cfg: RunConfig,
    problem=None,
    variant_key: tuple[int, int, int] | None = None,
) -> EvalSpec:
    """The evaluation task of a run: its robot and scenario (``simulation``), weights,
    continuity sampling (``search.num_timestamps``), robust evaluation (``robust``,
    ``randomise``) and the balance law every rollout plays (``balance``; a problem with
    gain genes gives each genome its own gains).

    Args:
      cfg: the run's config.
      problem: decodes the genomes; None: the candidates are gaits (re-simulation).
      variant_key: (seed, stage, generation) of the generation evaluated, whose variants
        robust evaluation plays; None: the nominal robot (re-simulation of gaits, which
        stays nominal even for a robust run).
    """
    sim = cfg.simulation
    return EvalSpec(
        decode_fn=None if problem is None else problem.decode,
        fitness=cfg.fitness,
        num_cycles=sim.num_cycles,
        duration_s=sim.duration_s,
        moving_speed=sim.moving_speed,
        sim_dt=sim.sim_dt,
        num_timestamps=cfg.search.num_timestamps,
        robot=sim.robot,
        servo=sim.servo,
        model=sim.model.overrides,
        robust=cfg.robust,
        ranges=cfg.randomise,
        variant_key=variant_key,
        balance=run_balance(cfg),
    )


def run_balance(cfg: RunConfig):  # noqa: ANN201 - a BalanceConfig
    """The balance law a run plays: its ``[balance]``, on for representation 'gains'."""
    return cfg.balance.law(True if cfg.search.representation == "gains" else None)
