"""Identification: fit the simulator's servo and body parameters to recordings.

``replay`` plays a recording in the simulator and measures the error, ``space`` names
the fittable parameters and their boxes, ``fit`` runs CMA-ES (a bounded 1-D search for
one coordinate), ``robotfile`` writes the result as a robot file, ``synthetic`` makes
recordings of a robot with known parameters.

``per_servo`` fits each servo of a calibration (one recording per servo) on its own.

May import: ``recording``, ``servotest``, ``sim``, ``robot``, ``errors``; never ``live`` (it fits
recordings, it does not make them), ``evolve``, ``cli``.
"""

from evogait.identify.fit import DEFAULT_PARAMS, Fit, identify
from evogait.identify.replay import ReplayGait, replay_error, segments
from evogait.identify.space import PARAMETERS, parse_params

__all__ = [
    "DEFAULT_PARAMS",
    "PARAMETERS",
    "Fit",
    "ReplayGait",
    "identify",
    "parse_params",
    "replay_error",
    "segments",
]
