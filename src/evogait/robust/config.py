"""The ``[randomise]`` table: the range of every physical parameter a variant may take.

Each entry is a closed interval ``[lo, hi]`` drawn uniformly (a zero-width interval
fixes the parameter), except the compliance slope, a set of AX-12 slope steps drawn with
equal chance. Scales multiply the base robot's value; the floor friction is absolute.
The first six defaults are the ranges of the first measured robustness baseline; the rest
come from the fact sheet's measurements where it has them (voltage, stiffness, latency) and
are estimates [E] where it has none (CoM, floor slope, noise). A variant also draws a
noise seed, last; a gait's own per-servo compliance slopes (from RoboPlus pages)
override the drawn slope. The ``servo_*`` ranges are drawn per servo (each unit its
own stiffness, extra latency, dead band, punch and zero; ``SERVO_PARAMETERS``); their
defaults (``NO_SPREAD``) make every servo the same. Named ranges (``NAMED_RANGES``:
``default``, ``field``) stand wherever a ranges file does (``resolve_ranges``).

Example:
  >>> cfg = parse_ranges({"floor_friction": [0.6, 0.9]}, "ranges.toml")
  >>> cfg.floor_friction, cfg.mass_scale
  ((0.6, 0.9), (0.9, 1.1))
  >>> try:
  ...     parse_ranges({"mass_scale": [1.2, 1.0]}, "ranges.toml")
  ... except RangesError as error:
  ...     print(error)
  ranges.toml: mass_scale: lo must not exceed hi, got [1.2, 1.0]
"""

from __future__ import annotations

import typing
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any

from pydantic import AfterValidator, Field, ValidationError

from evogait.checks import short_repr
from evogait.errors import InputError
from evogait.section import Section
from evogait.userfile import load_document

COMPLIANCE_SLOPES = (2, 4, 8, 16, 32, 64, 128)
"""The AX-12's seven compliance-slope steps in ticks (fact sheet section 5)."""
MAX_RANGES_BYTES = 64 * 1024
"""Largest ranges file read."""


class RangesError(InputError, ValueError):
    """A ``[randomise]`` table that cannot be used; the message is one line naming the key."""


def _ordered(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise ValueError("lo must not exceed hi")
    return value


def _interval(lo: float, hi: float) -> Any:
    """A [lo, hi] pair inside lo..hi (a list in TOML/JSON; its numbers stay strict)."""
    bound = Annotated[float, Field(ge=lo, le=hi)]
    return Annotated[tuple[bound, bound], Field(strict=False), AfterValidator(_ordered)]


def _slopes(value: tuple[int, ...]) -> tuple[int, ...]:
    if any(v not in COMPLIANCE_SLOPES for v in value):
        raise ValueError(f"every slope must be one of {', '.join(map(str, COMPLIANCE_SLOPES))}")
    if len(set(value)) != len(value):
        raise ValueError("slopes must not repeat")
    return value


class RandomiseConfig(Section):
    """Per physical parameter of ``RobotParams``, the values a random variant may take."""

    mass_scale: _interval(0.25, 4.0) = (0.9, 1.1)
    """Factor on the total mass (every link mass and inertia)."""
    floor_friction: _interval(0.01, 5.0) = (0.5, 1.1)
    """Sliding friction of sole on floor (absolute)."""
    stall_torque_scale: _interval(0.1, 2.0) = (0.75, 1.05)
    """Factor on the servo stall torque (a lower supply voltage; it also scales kp and the
    back-EMF damping, which the model derives from it)."""
    compliance_slope: Annotated[
        tuple[int, ...], Field(min_length=1, strict=False), AfterValidator(_slopes)
    ] = (16, 32, 64)
    """Compliance slopes in ticks, each drawn with equal chance."""
    armature_scale: _interval(0.1, 10.0) = (0.5, 2.0)
    """Factor on the reflected rotor inertia of every joint."""
    gear_friction_scale: _interval(0.0, 10.0) = (0.5, 2.0)
    """Factor on the gear-train dry friction of every joint."""
    supply_voltage_v: _interval(6.0, 14.0) = (10.5, 12.6)
    """Battery voltage (absolute): a 3-cell LiPo from sagging under load to fully
    charged (nominal 11.1 V); scales every servo torque and the no-load speed."""
    stiffness_scale: _interval(0.1, 10.0) = (0.75, 1.08)
    """Factor on the measured servo stiffness: the whole-robot fit's gain scales."""
    latency_s: _interval(0.0, 0.2) = (0.014, 0.05)
    """Goal-to-servo delay in s (absolute): the measured bus and actuator latencies."""
    torso_com_x_m: _interval(-0.05, 0.05) = (-0.01, 0.01)
    """Torso centre-of-mass shift forward (absolute, m) [E]."""
    torso_com_y_m: _interval(-0.05, 0.05) = (-0.005, 0.005)
    """Torso centre-of-mass shift to the left (absolute, m) [E]."""
    floor_pitch_rad: _interval(-0.2, 0.2) = (-0.0175, 0.0175)
    """Floor slope, positive downhill ahead (absolute, rad; 1 degree) [E]."""
    floor_roll_rad: _interval(-0.2, 0.2) = (-0.0175, 0.0175)
    """Floor slope, positive down to the left (absolute, rad) [E]."""
    init_pose_noise_rad: _interval(0.0, 0.2) = (0.0, 0.01)
    """Largest start-pose error per joint (absolute, rad; about 2 ticks) [E]."""
    goal_noise_rad: _interval(0.0, 0.1) = (0.0, 0.005)
    """Standard deviation of the noise on every goal (absolute, rad; about a tick) [E]."""
    backlash_rad: _interval(0.0, 0.05) = (0.0, 0.0)
    """Gear backlash, the link's total free play (absolute, rad). No AX-12 figure exists,
    so none by default; [0, 0.01] spans Webots' MX-28 figure [E]. A variant with
    backlash simulates about 1.5x slower (a second hinge per servo)."""
    # Per servo: each of the robot's servos draws its own value (sampler.servo_draws).
    servo_stiffness_scale: _interval(0.1, 10.0) = (1.0, 1.0)
    """Per servo, a factor on its stiffness (on top of ``stiffness_scale``): units differ;
    the one measured servo leaves kp at slope 32 anywhere in 9-18 N m/rad [V]/[E]."""
    servo_latency_s: _interval(-0.2, 0.2) = (0.0, 0.0)
    """Per servo, its delay beyond the common ``latency_s`` (s): a spread of latencies
    shifts the servos against one another (measured 17.4-50.2 ms over units [V]). It may
    be negative (an identified servo's error either way, ``adapt.ranges``); a servo's
    latency is never below 0 (the sampler clamps it)."""
    servo_deadband_ticks: _interval(-32.0, 32.0) = (0.0, 0.0)
    """Per servo, dead band beyond the compliance margin, in ticks (a unit's own play at
    the potentiometer) [E]. It may be negative (around an identified band); a servo's
    band is never below 0 (the sampler clamps it)."""
    servo_punch_scale: _interval(0.0, 10.0) = (1.0, 1.0)
    """Per servo, a factor on its punch torque (how hard its motor starts) [E]."""
    servo_zero_offset_ticks: _interval(-64.0, 64.0) = (0.0, 0.0)
    """Per servo, where its real zero lies from the model's, in ticks (assembly and
    calibration error): the joint settles that far from the commanded angle [E]."""


SERVO_PARAMETERS: tuple[str, ...] = (
    "servo_stiffness_scale",
    "servo_latency_s",
    "servo_deadband_ticks",
    "servo_punch_scale",
    "servo_zero_offset_ticks",
)
"""Names of the per-servo parameters, in the order each servo draws them (frozen like
``PARAMETERS``), from its own generator ``default_rng([seed, stage, generation, trial,
servo ID])``: the trial's own draws stay what they were."""
NO_SPREAD: Mapping[str, tuple[float, float]] = MappingProxyType(
    {name: RandomiseConfig.model_fields[name].default for name in SERVO_PARAMETERS}
)
"""Per-servo ranges that leave every servo as the base robot has it (the defaults): a
variant of such a range holds no per-servo values."""
PARAMETERS: tuple[str, ...] = tuple(
    name for name in RandomiseConfig.model_fields if name not in SERVO_PARAMETERS
)
"""Names of the randomised whole-robot parameters, in the order a variant draws them.
The order is frozen: a parameter added later draws after the ones before it, so configs
made before it draw the same variants."""
NOISE_SEED_AFTER = "goal_noise_rad"
"""The variant's noise seed is drawn right after this parameter (where it was last before
``backlash_rad`` joined)."""
ADDED_RANGES: dict[str, tuple[float, float]] = {"backlash_rad": (0.0, 0.0), **NO_SPREAD}
"""Ranges added after robust runs were written without them, with what those runs did."""


def _bounds(name: str) -> tuple[float, float]:
    """The (lo, hi) an interval field's ends must lie in (its ``_interval`` bounds)."""
    (end, _) = typing.get_args(RandomiseConfig.model_fields[name].annotation)
    limits = {type(m).__name__: m for m in typing.get_args(end)[1].metadata}
    return (limits["Ge"].ge, limits["Le"].le)


BOUNDS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {name: _bounds(name) for name in RandomiseConfig.model_fields if name != "compliance_slope"}
)
"""Per interval parameter (per-servo ones too), the (lo, hi) both ends of its range must
lie in; the compliance slope's values are COMPLIANCE_SLOPES."""


def parse_ranges(data: Any, source: str) -> RandomiseConfig:
    """Validate a ``[randomise]`` table (or a document holding one under ``randomise``).

    Args:
      data: the table; keys left out keep their defaults.
      source: what to call it in messages (a file name).

    Returns:
      The RandomiseConfig; RangesError (one line naming the key) if it is invalid.
    """
    if isinstance(data, Mapping) and set(data) == {"randomise"}:
        data = data["randomise"]
    try:
        return RandomiseConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = ".".join(str(p) if len(str(p)) <= 40 else short_repr(str(p)) for p in err["loc"][:1])
        msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
        msg = msg.removeprefix("Value error, ")
        pair = loc != "compliance_slope" and (len(err["loc"]) > 1 or err["type"] == "too_long")
        if pair and err["type"] in ("missing", "too_long"):
            msg = "must be a pair [lo, hi]"
        if err["type"] != "extra_forbidden":
            msg += f", got {short_repr(_as_given(data, err['loc'][:1], err.get('input')))}"
        where = f"{source}: {loc}: " if loc else f"{source}: "
        raise RangesError((where + msg).replace("\n", " ")) from None


def _as_given(data: Any, loc: tuple[Any, ...], fallback: Any) -> Any:
    """The value the table holds at its top-level key ``loc`` (the whole entry)."""
    if loc and isinstance(data, Mapping) and loc[0] in data:
        return data[loc[0]]
    return fallback


def load_ranges(path: str | Path) -> RandomiseConfig:
    """Read a TOML (or, for a .json name, JSON) ranges file; RangesError (one line) if bad."""
    p = Path(path)
    data = load_document(p, "ranges file", MAX_RANGES_BYTES, RangesError)  # the bounded reader
    return parse_ranges(data, str(p))


FIELD_RANGES: Mapping[str, Any] = MappingProxyType(
    {
        "mass_scale": (0.9, 1.1),
        "floor_friction": (0.5, 1.1),
        "stall_torque_scale": (0.75, 1.05),
        "compliance_slope": (16, 32, 64),
        "armature_scale": (0.5, 2.0),
        "gear_friction_scale": (0.5, 2.0),
        "supply_voltage_v": (9.9, 12.6),
        "stiffness_scale": (0.75, 1.08),
        "latency_s": (0.0174, 0.0174),
        "torso_com_x_m": (-0.01, 0.01),
        "torso_com_y_m": (-0.005, 0.005),
        "floor_pitch_rad": (-0.035, 0.035),
        "floor_roll_rad": (-0.035, 0.035),
        "init_pose_noise_rad": (0.0, 0.035),
        "goal_noise_rad": (0.0, 0.005),
        "backlash_rad": (0.0, 0.01),
        "servo_stiffness_scale": (0.7, 1.0),
        "servo_latency_s": (0.0, 0.0328),
        "servo_deadband_ticks": (0.0, 1.0),
        "servo_punch_scale": (0.5, 2.0),
        "servo_zero_offset_ticks": (-4.0, 4.0),
    }
)
"""The ``field`` ranges: what a real Type A may be, by the fact sheet (every range,
with its evidence, in experiments/ranges/field.toml; a test keeps the two the same)."""
NAMED_RANGES: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {"default": MappingProxyType({}), "field": FIELD_RANGES}
)
"""Ranges by name, wherever a ranges file is accepted (``--ranges field``): ``default``
(RandomiseConfig's defaults) and ``field`` (FIELD_RANGES)."""


def resolve_ranges(spec: str | Path | None) -> RandomiseConfig:
    """The ranges ``--ranges SPEC`` means: None = the defaults, a key of NAMED_RANGES,
    else a TOML/JSON file (``load_ranges``; write ./field for a file named like a set).

    RangesError (one line) for a file that is missing or invalid.
    """
    if spec is None:
        return RandomiseConfig()
    if isinstance(spec, str) and spec in NAMED_RANGES:
        return parse_ranges(dict(NAMED_RANGES[spec]), spec)
    path = Path(spec)
    try:
        exists = path.exists()
    except OSError:  # a name too long for a path, say
        exists = False
    if not path.suffix and not exists:  # most likely a mistyped name
        names = ", ".join(NAMED_RANGES)
        raise RangesError(
            f"{short_repr(str(spec), 80)}: no such ranges file, nor named ranges ({names})"
        )
    return load_ranges(path)
