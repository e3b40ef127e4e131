"""Base of every config section: strict types, finite floats, unknown keys refused, frozen.

Each subsystem declares its own section next to its code (``fitness.FitnessConfig``,
``sim.config.SimulationConfig``, ``evaluate.config.EvaluationConfig``, the search's
``evolve.search_config.SearchConfig``); ``evolve.config.RunConfig`` puts them together and is
the one place config files and command-line flags are validated.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Section(BaseModel):
    """A frozen, strictly validated config section.

    strict: "12", 12.5 or true where an int belongs (and "1.5" or true for a float) are
    refused; allow_inf_nan: every float is finite; extra: an unknown key is an error.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)
