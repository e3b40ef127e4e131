"""The robot options of ``evogait model`` and ``simulate``, bounded like a run's."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from evogait.evolve.config_validation import validate_section
from evogait.robot.params import MassKg
from evogait.section import Section
from evogait.sim.config import DurationS, MovingSpeed, NumCycles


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
