"""A longer-legged Bioloid Premium Type A: a parametric variant that proves the robot seam.

No public model or dimensions of the Premium Type B or Type C were found (fact sheet
section 1: "treat any B/C geometry as [E]"; the repository named bioloid_b holds a
Type A), so the second robot is honestly a variant of the Type A, not a Robotis build:
the same 18 AX-12A servos, IDs, axes, zero ticks, limits, ready pose and names, with
thigh and shin each about 20 % longer [E].

Why these numbers [E]: +15 mm thigh (75 -> 90 mm) and +14 mm shin (71 -> 85 mm) make
the robot 29 mm taller with straight legs (351 -> 380 mm) and lift the tracked point P
in the ready crouch by 22 mm (277 -> 299 mm), and the centre of mass with it: enough to
change how the robot stands and falls, while the ready crouch still holds on AX-12As at the
default compliance slope (tests/robot/test_bioloid_a_long.py stands it for 2 s). The
thigh and the non-servo part of the shin are plastic frames, so their masses scale
with length; servos, torso, arms, hips, ankles and feet keep the Type A's masses.

Holds its ``SPEC`` and ``LONG_LEGS``. May import: ``evogait.robot.bioloid_a`` (whose
spec and builder it varies) and nothing else of evogait.
"""

from __future__ import annotations

import functools

from evogait.robot.bioloid_a import SPEC as TYPE_A_SPEC
from evogait.robot.bioloid_a.build import build_xml
from evogait.robot.bioloid_a.params import (
    LEG_LINK_MASSES,
    SERVO_MASS_KG,
    SHIN_LENGTH_M,
    THIGH_LENGTH_M,
    LegBuild,
)

THIGH_LENGTH_M_LONG = 0.090
"""Hip pitch to knee [E]: the Type A's 75 mm + 15 mm."""
SHIN_LENGTH_M_LONG = 0.085
"""Knee to ankle pitch [E]: the Type A's 71 mm + 14 mm."""

_THIGH_KG = LEG_LINK_MASSES["thigh"] * THIGH_LENGTH_M_LONG / THIGH_LENGTH_M
_SHIN_FRAMES_KG = (LEG_LINK_MASSES["shin"] - SERVO_MASS_KG) * SHIN_LENGTH_M_LONG / SHIN_LENGTH_M

LONG_LEGS = LegBuild(
    model_name="bioloid_type_a_long",
    thigh_length_m=THIGH_LENGTH_M_LONG,
    shin_length_m=SHIN_LENGTH_M_LONG,
    leg_link_masses={
        **LEG_LINK_MASSES,
        "thigh": _THIGH_KG,
        "shin": SERVO_MASS_KG + _SHIN_FRAMES_KG,
    },
)
PHYSICAL_MASS_KG = LONG_LEGS.physical_mass_kg()  # 1.7212 kg: 21 g of longer frames

SPEC = TYPE_A_SPEC.variant(
    name="bioloid-a-long",
    title="Bioloid Premium Type A with long legs (a parametric variant)",
    model_name=LONG_LEGS.model_name,
    physical_mass_kg=PHYSICAL_MASS_KG,
    mass_presets_kg={"vrep": 0.58, "physical": PHYSICAL_MASS_KG},
    build_xml_fn=functools.partial(build_xml, leg=LONG_LEGS),
)

__all__ = ["LONG_LEGS", "PHYSICAL_MASS_KG", "SPEC"]
