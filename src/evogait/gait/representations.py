"""GAITS: each gait representation's name (a gait file's ``representation``) -> its class.

The four forms of thesis section 3.4. Gait files read a document's representation
here, and ``evogait.gait`` exports the mapping.
"""

from __future__ import annotations

from evogait.gait.base import Gait
from evogait.gait.fourier import FourierGait
from evogait.gait.matrix import MatrixGait
from evogait.gait.polynomial import PolynomialGait
from evogait.gait.sinusoid import SinusoidGait

GAITS: dict[str, type[Gait]] = {
    "matrix": MatrixGait,
    "polynomial": PolynomialGait,
    "sinusoid": SinusoidGait,
    "fourier": FourierGait,
}

__all__ = ["GAITS"]
