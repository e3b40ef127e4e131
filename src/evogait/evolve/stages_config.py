"""``[[stages]]`` of a run: the weight curriculum, one table per stage."""

from __future__ import annotations

from pydantic import Field

from evogait.evolve.config_bounds import MAX_GENERATIONS
from evogait.robot.params import MassKg
from evogait.section import Section


class StageConfig(Section):
    """``[[stages]]``: one step of the weight curriculum; each starts from the previous
    stage's final population."""

    mass_kg: MassKg
    """Total robot mass for this stage, in kg."""
    generations: int = Field(ge=1, le=MAX_GENERATIONS)
    """Generations in this stage (generation 0 is the evaluated initial population)."""
