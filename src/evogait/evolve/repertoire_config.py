"""``[search.repertoire]``: quality-diversity search (strategy 'repertoire', pyribs), a grid
over behaviour descriptors.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from evogait.evolve.config_bounds import PathText
from evogait.section import Section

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
