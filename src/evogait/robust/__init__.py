"""Randomised physics: the ``[randomise]`` ranges, the variant sampler and the robustness test.

A gait that walks on the nominal model may fall on the real robot; ``variants`` draws
robots whose mass, floor, servo torque, stiffness, armature and gear friction vary within
``RandomiseConfig``, deterministically from (seed, stage, generation, trial), and
``robustness`` measures how a gait fares on them (``evogait robustness``).

May import: ``sim``, ``robot``, ``gait``, ``balance``, ``fitness``, ``metrics``, ``score``,
``evaluate`` (its worker bound and evaluators) and the base (``errors``, ``checks``,
``section``, ``userfile``); never ``evolve``, ``viz``, ``cli``.
"""

from evogait.robust.config import (
    COMPLIANCE_SLOPES,
    PARAMETERS,
    RandomiseConfig,
    RangesError,
    load_ranges,
    parse_ranges,
)
from evogait.robust.sampler import apply, draws, nominal, variants
from evogait.robust.stats import quantiles, wilson_interval


def __getattr__(name: str):  # noqa: ANN202
    # ``robustness`` simulates, so it imports mujoco: loaded on first use, so that the
    # configs (which import this package) leave the choice of GL backend to the video.
    if name == "robustness":
        from evogait.robust.robustness import robustness

        # Importing the submodule bound its name here; the function takes it back.
        globals()["robustness"] = robustness
        return robustness
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "COMPLIANCE_SLOPES",
    "PARAMETERS",
    "RandomiseConfig",
    "RangesError",
    "apply",
    "draws",
    "load_ranges",
    "nominal",
    "parse_ranges",
    "quantiles",
    "robustness",
    "variants",
    "wilson_interval",
]
