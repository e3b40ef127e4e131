"""Gait representations (thesis section 3.4), their registry, built-ins and gait files.

``GAITS`` maps each representation's ``name`` to its class; ``BUILTIN_GAITS`` maps
built-in gait names to factories ("original", the thesis' start gait; "robust", the
robust-evolved 1.7 kg gait; "fast", the fast 1.7 kg walk; "ready",
standing still in the walk-ready pose; "backward", "turn-left", "turn-right",
"side-left", "side-right", the steering gaits chosen from a repertoire);
``load_gait`` resolves either a built-in name or a gait-file path.

Holds ``Gait`` (``base``), the representations (``matrix``; ``function``, the base of
``polynomial``, ``sinusoid``, ``fourier``), their registry (``representations``), the
original gait (``original``), mirroring (``mirror``), gait files (``file``) and the
packaged built-ins (``data/``). May import: numpy and, of evogait, ``checks``,
``errors``, ``units``, ``atomic``, ``userfile`` and the robot package; nothing that
runs or scores gaits (``sim``, ``evaluate``, ``evolve``, ...), which import this one.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import numpy as np

from evogait.checks import short_repr
from evogait.gait.base import Gait
from evogait.gait.file import (
    GaitFileError,
    gait_from_dict,
    gait_to_dict,
    load_gait_file,
    save_gait,
    servo_range_problem,
)
from evogait.gait.fourier import FourierGait
from evogait.gait.matrix import MatrixGait
from evogait.gait.original import ORIGINAL_SECONDS_PER_PHASE, original_gait
from evogait.gait.polynomial import PolynomialGait
from evogait.gait.representations import GAITS
from evogait.gait.sinusoid import SinusoidGait
from evogait.robot import default_robot

ROBUST_GAIT_FILE = "data/robust.json"
"""The built-in ``robust`` gait, a gait file in this package; its ``meta.made_by`` says
how it was made (config, seed, evogait version, run)."""


FAST_GAIT_FILE = "data/fast.json"
"""The built-in ``fast`` gait, a gait file in this package; ``meta.made_by`` records the
two runs that made it (commands, configs, seeds, optimiser, evogait version)."""


def _packaged(name: str) -> Gait:
    ref = resources.files(__name__).joinpath(name)
    with resources.as_file(ref) as path:
        return load_gait_file(path)


def robust_gait() -> Gait:
    """The robust-evolved 1.7 kg gait: the best of ``experiments/robust_curriculum.toml``
    (seed 0), every individual scored on 5 random variants of the robot."""
    return _packaged(ROBUST_GAIT_FILE)


def fast_gait() -> Gait:
    """The fast 1.7 kg walk: CMA-ES over the oscillator genome and the period,
    ``experiments/fast_walk.toml`` from standing, then ``experiments/fast_robust.toml``
    scored on 6 random variants per individual."""
    return _packaged(FAST_GAIT_FILE)


def ready_gait() -> Gait:
    """Standing still in the Robotis walk-ready pose (MTN page 31), period 1 s: the start
    that is no gait, for searches from nothing (e.g. the oscillator genome at zero
    amplitude); arms and hip yaw held as in the original gait."""
    spec = default_robot()
    ids = spec.gait_ids
    ready = np.array(spec.ready_pose_ticks, dtype=float)[spec.index(ids)]
    return MatrixGait(
        table=ready[:, None].repeat(4, axis=1),
        motor_ids=ids,
        units="ax12",
        period_s=1.0,
        hold=original_gait().hold,
    )


STEERING_GAITS = ("backward", "turn-left", "turn-right", "side-left", "side-right")
"""The steering built-ins, each chosen from a repertoire run at 1.7 kg by
``experiments/select_steering.py`` (``meta.selection``: cell, archive values, nominal and
validation numbers; ``meta.made_by``: commands, config, seed, commit), the cells a stock
Robotis motion file has beside its forward walk; data/<name>.json in this package."""


def steering_gait(name: str) -> Gait:
    """The steering built-in ``name`` (one of ``STEERING_GAITS``)."""
    if name not in STEERING_GAITS:
        raise GaitFileError(f"{short_repr(name, 40)}: not a steering gait {STEERING_GAITS}")
    return _packaged(f"data/{name}.json")


BUILTIN_GAITS: dict[str, Callable[[], Gait]] = {
    "original": original_gait,
    "robust": robust_gait,
    "fast": fast_gait,
    "ready": ready_gait,
    **{name: (lambda n=name: steering_gait(n)) for name in STEERING_GAITS},
}


def load_gait(spec: str | os.PathLike[str]) -> Gait:
    """A built-in gait by name, or the gait stored in a gait file.

    Args:
      spec: a key of BUILTIN_GAITS (e.g. "original") or a path to a gait file.

    Returns:
      The gait. Raises GaitFileError if spec is neither a built-in nor a valid file.
    """
    if isinstance(spec, str) and spec in BUILTIN_GAITS:
        return BUILTIN_GAITS[spec]()
    path = Path(spec)
    try:
        exists = path.exists()
    except (OSError, ValueError):  # a NUL in the name, a name too long
        exists = False
    if not exists:
        raise GaitFileError(
            f"{short_repr(str(spec), 80)}: no such gait file, and not a built-in gait "
            f"({', '.join(BUILTIN_GAITS)})"
        )
    return load_gait_file(path)


__all__ = [
    "BUILTIN_GAITS",
    "GAITS",
    "STEERING_GAITS",
    "ORIGINAL_SECONDS_PER_PHASE",
    "FourierGait",
    "Gait",
    "GaitFileError",
    "MatrixGait",
    "PolynomialGait",
    "SinusoidGait",
    "gait_from_dict",
    "gait_to_dict",
    "load_gait",
    "load_gait_file",
    "original_gait",
    "save_gait",
    "servo_range_problem",
    "steering_gait",
]
