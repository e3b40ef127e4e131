"""``[evaluation]``: where a run is evaluated. These settings never change a result,
except the physics engine: the CPU backends (threads, processes, Ray) give the same bits,
the warp backend (MuJoCo Warp, float32) a close but different result.

A resumed run may take other values (``evogait resume --workers``) on the same engine,
and the run's config digest leaves this section out (``evolve.rundir.config_sha256``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from evogait.evaluate import BACKENDS
from evogait.section import Section

MAX_WORKERS = 1024
"""Threads, processes or Ray actors: more than the cores of a large cluster's share."""


class EvaluationConfig(Section):
    """Evaluation backend and its workers (results are bit-identical on every CPU one)."""

    backend: Literal[tuple(BACKENDS)] = "threads"  # type: ignore[valid-type]
    """Evaluation backend (a key of evaluate.BACKENDS): threads, processes and ray give
    the same result; warp (MuJoCo Warp on a GPU) a close one (``evaluate.warp``)."""
    workers: int = Field(2, ge=1, le=MAX_WORKERS)
    """Threads, worker processes or Ray actors (results do not depend on it)."""
    address: str | None = Field(None, min_length=1, max_length=255, pattern=r"^[!-~]+$")
    """Ray cluster address (HOST:PORT or 'auto'); none starts a local Ray for the run."""
    device: str | None = Field(None, pattern=r"^(cpu|cuda(:[0-9]{1,2})?)$")
    """Warp device of the warp backend ('cpu', 'cuda', 'cuda:N'); none: the first GPU,
    else Warp's CPU device. A warp run is deterministic on one device."""


__all__ = ["MAX_WORKERS", "EvaluationConfig"]
