"""Balance gains as genes: evolved with the gait, or tuned alone for a fixed gait.

The gyro balance law's four gains (``balance.law.GAIN_NAMES``: knee, ankle pitch, hip
roll, ankle roll) become four genes in [0, 1023] like every gene (``timebase.GENE_HI``;
CMA-ES and the GA's operators work on that range), mapped linearly onto the gains
``0 .. gain_max`` ticks per count (``[balance] gain_max``, 0.5 by default; a negative
gain would turn the joints with the rotation):

  gain = gain_max * clip(gene, 0, 1023) / 1023.

Two problems:

- ``WithGains`` (``[balance] evolve = true``): any representation's genome plus the
  gain genes. A one-row genome (the oscillator's, (1, n)) gains four columns, (1, n + 4);
  a matrix genome (M, T) four rows, (M + 4, T), each row's mean one gene (as the period
  gene's row: the thesis' operators act on them as on any row).
- ``FixedGait`` (``search.representation = "gains"``): the genome is the four gains
  alone, (1, 4), over the run's start gait, which every genome plays unchanged.

Either decoder has ``balance_of(genome)``: the run's ``[balance]`` (enabled, its filter
and limit) with the genome's gains, which evaluation plays (``EvalSpec.balances``) and a
run's best gait file carries as ``meta.balance`` (so ``simulate`` replays it balanced).

Example:
  >>> from evogait.balance import BalanceConfig
  >>> from evogait.gait import original_gait
  >>> problem = FixedGait(original_gait(), balance=BalanceConfig(enabled=True))
  >>> genome = np.array([[1023.0, 0.0, 511.5, 255.75]])
  >>> problem.decode.balance_of(genome).gains()
  (0.5, 0.0, 0.25, 0.125)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from evogait.balance.config import BalanceConfig, BalanceError
from evogait.balance.law import GAIN_NAMES, MAX_GAIN
from evogait.evolve.timebase import GENE_HI, GENE_LO
from evogait.gait import Gait

NUM_GAINS = len(GAIN_NAMES)
"""Gain genes: one per joint group."""
DEFAULT_GAIN_MAX = 0.5
"""Largest evolved gain in ticks per count (by hand, 0.5 on the knees and ankles
already falls on most variants; 0.1 is the default)."""


def gains_of(genes: np.ndarray, gain_max: float) -> tuple[float, ...]:
    """The gains of four genes: ``gain_max * clip(gene, 0, 1023) / 1023``."""
    g = np.clip(np.asarray(genes, dtype=float).reshape(NUM_GAINS), GENE_LO, GENE_HI)
    return tuple(float(v) for v in gain_max * g / GENE_HI)


def genes_of(gains: tuple[float, ...] | list[float], gain_max: float) -> np.ndarray:
    """Four genes of ``gains`` (the inverse of ``gains_of`` within 0..gain_max)."""
    g = np.asarray(gains, dtype=float).reshape(NUM_GAINS)
    return np.clip(g / gain_max * GENE_HI, GENE_LO, GENE_HI)


def check_gains(balance: BalanceConfig, gain_max: float, where: str) -> None:
    """Refuse (one line) start gains outside 0..gain_max: the genes could not hold them."""
    if not 0 < gain_max <= MAX_GAIN:
        raise BalanceError(f"{where}: gain_max must be in (0, {MAX_GAIN:g}], got {gain_max:g}")
    for name, g in zip(GAIN_NAMES, balance.gains(), strict=True):
        if not 0 <= g <= gain_max:
            raise BalanceError(
                f"{where}: balance.{name} {g:g} is outside the evolved range 0..{gain_max:g} "
                "(balance.gain_max)"
            )


@dataclass(frozen=True)
class SameGait:
    """Picklable decode of an empty genome: the fixed gait itself."""

    gait: Gait

    def __call__(self, genome: np.ndarray) -> Gait:
        return self.gait


@dataclass(frozen=True)
class GainDecoder:
    """Picklable ``decode_fn`` of a genome with gain genes: the gait of the rest of the
    genome (``inner``), and ``balance_of`` the gains."""

    inner: Any
    """Decodes the genome less its gain genes."""
    base: BalanceConfig
    """The run's balance (enabled; filter, limit); its gains are replaced."""
    gain_max: float
    rows: bool
    """Gain genes as four rows (a matrix genome) or as four columns (a one-row genome)."""

    def split(self, genome: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the rest of the genome, the four gain genes)."""
        genome = np.asarray(genome, dtype=float)
        if self.rows:
            return genome[:-NUM_GAINS], genome[-NUM_GAINS:].mean(axis=1)
        return genome[:, :-NUM_GAINS], genome[0, -NUM_GAINS:]

    def __call__(self, genome: np.ndarray) -> Gait:
        return self.inner(self.split(genome)[0])

    def balance_of(self, genome: np.ndarray) -> BalanceConfig:
        """The balance law this genome plays: the run's, with its gains."""
        return self.base.with_gains(gains_of(self.split(genome)[1], self.gain_max))


@dataclass(frozen=True)
class WithGains:
    """A representation's problem with the four gain genes appended (``[balance] evolve``)."""

    inner: Any
    """The representation's problem (``TickMatrix``, ``Oscillator``)."""
    balance: BalanceConfig
    """The run's balance (enabled): the start genome's gains, the filter and limit."""
    gain_max: float = DEFAULT_GAIN_MAX

    def __post_init__(self) -> None:
        if not self.balance.enabled:
            raise BalanceError("balance.evolve needs balance.enabled = true")
        check_gains(self.balance, self.gain_max, "[balance]")

    @property
    def name(self) -> str:
        return self.inner.name

    @property
    def lo(self) -> float:
        return self.inner.lo

    @property
    def hi(self) -> float:
        return self.inner.hi

    @property
    def template(self) -> Gait:
        return self.inner.template

    @property
    def rows(self) -> bool:
        return self.inner.genome_shape[0] > 1

    @property
    def genome_shape(self) -> tuple[int, int]:
        m, n = self.inner.genome_shape
        return (m + NUM_GAINS, n) if self.rows else (m, n + NUM_GAINS)

    def encode(self, gait: Gait) -> np.ndarray:
        """The inner genome of ``gait`` with the run's start gains."""
        genome = self.inner.encode(gait)
        genes = genes_of(self.balance.gains(), self.gain_max)
        if self.rows:
            return np.vstack([genome, np.repeat(genes[:, None], genome.shape[1], axis=1)])
        return np.hstack([genome, genes[None, :]])

    @property
    def decode(self) -> GainDecoder:
        return GainDecoder(self.inner.decode, self.balance, self.gain_max, self.rows)


@dataclass(frozen=True)
class FixedGait:
    """Representation 'gains': the four balance gains tuned for the fixed start gait.

    The genome is (1, 4); every genome plays ``template`` unchanged with its gains.
    Use it with strategy 'cmaes' (``experiments/balance_tune_stock.toml``).
    """

    template: Gait
    balance: BalanceConfig = BalanceConfig(enabled=True)
    """The run's balance (enabled): the start gains, the filter and limit."""
    gain_max: float = DEFAULT_GAIN_MAX
    timebase: Any = None
    """Must be None: the gait, and so its period, is fixed."""

    name = "gains"
    lo, hi = GENE_LO, GENE_HI

    def __post_init__(self) -> None:
        if self.timebase is not None:
            raise BalanceError("representation 'gains' plays a fixed gait: no period gene")
        if not self.balance.enabled:
            raise BalanceError("representation 'gains' needs balance.enabled = true")
        check_gains(self.balance, self.gain_max, "[balance]")

    @property
    def genome_shape(self) -> tuple[int, int]:
        return (1, NUM_GAINS)

    def encode(self, gait: Gait) -> np.ndarray:
        """The run's start gains (the gait is the fixed one whatever is given)."""
        return genes_of(self.balance.gains(), self.gain_max)[None, :]

    @property
    def decode(self) -> GainDecoder:
        return GainDecoder(SameGait(self.template), self.balance, self.gain_max, rows=False)


__all__ = [
    "DEFAULT_GAIN_MAX",
    "NUM_GAINS",
    "FixedGait",
    "GainDecoder",
    "SameGait",
    "WithGains",
    "check_gains",
    "gains_of",
    "genes_of",
]
