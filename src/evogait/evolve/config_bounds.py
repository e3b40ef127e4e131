"""Bounds and field types shared by a run config's tables and the command-line flags.

The domain bounds are declared once: config files and flags go through them (those of a
simulation and of evaluation live with their sections, ``sim.config`` and
``evaluate.config``). ``PathText`` and ``RunName`` are the checked text fields.
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import AfterValidator, Field

from evogait.units import TICKS_MAX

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


PathText = Annotated[
    str, Field(min_length=1, max_length=MAX_PATH_CHARS), AfterValidator(_path_text)
]
"""A file or folder name: no NUL, at most PATH_MAX characters."""
RunName = Annotated[str, Field(min_length=1, max_length=MAX_NAME_CHARS), AfterValidator(_run_name)]
