"""The environment's arguments checked as the command line checks them (``InputError``).

``BioloidWalkEnv`` checks every argument before it builds anything: mass and moving
speed by the bounds of ``evogait simulate --mass/--moving-speed``
(``evolve.simulate_options.SimulateOptions``), numbers by the CLI's ``Number`` parser,
angles as finite arrays of the robot's shape and the ``[fitness]`` table as a config
file's. Every message is one line that starts with ``SOURCE`` and names the argument.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from evogait.checks import parse_number
from evogait.errors import InputError
from evogait.evolve.config_validation import validate_section
from evogait.evolve.simulate_options import SimulateOptions
from evogait.fitness import FitnessConfig
from evogait.robot import DEFAULT_ROBOT, ROBOTS
from evogait.robot.params import SERVO_MODELS, RobotParams

SOURCE = "BioloidWalkEnv"
"""What the environment's error messages start with."""


def number(name: str, value: Any, kind: type, lo: float, hi: float) -> Any:
    """``value`` parsed as the command line parses a numeric flag.

    Args:
      name: the argument, for the message.
      value: what the caller passed (a numpy scalar is taken as its Python value).
      kind: ``int`` (a whole number) or ``float``.
      lo: the smallest value allowed.
      hi: the largest value allowed.

    Returns:
      The number (``checks.parse_number``, as ``cli.common.Number`` parses a flag:
      finite, a whole number for ``int``, within lo..hi); ``InputError`` naming
      ``name`` otherwise.
    """
    try:
        return parse_number(value, kind, lo, hi)
    except ValueError as exc:
        raise InputError(f"{SOURCE}: {name}: {exc}") from None


def angles(value: Any, j: int, name: str) -> np.ndarray:
    """``value`` as (j,) finite floats (shape first: ``np.clip`` would broadcast a wrong
    length and keep a NaN).

    Args:
      value: what the caller passed.
      j: the number of servos.
      name: the argument, for the message.

    Returns:
      The (j,) float array; ``InputError`` naming ``name`` (and the first bad element)
      otherwise.
    """
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{SOURCE}: {name} must be {j} numbers, got {short(value)}") from None
    if a.shape != (j,):
        raise InputError(f"{SOURCE}: {name} needs shape ({j},), got shape {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{SOURCE}: {name}[{i}] is {a[i]}: every value must be finite")
    return a


def short(value: Any) -> str:
    """``value`` as the messages show it (``checks.short_repr``)."""
    from evogait.checks import short_repr

    return short_repr(value)


def fitness_config(fitness: FitnessConfig | Mapping | None) -> FitnessConfig:
    """The ``[fitness]`` weights, validated as a config file's table.

    Args:
      fitness: a ``FitnessConfig``, its dict, or None (the defaults).

    Returns:
      The weights; one ``InputError`` line naming the key otherwise
      (``BioloidWalkEnv: fitness: energy: Input should be a valid number, got 'x'``).
    """
    if isinstance(fitness, FitnessConfig):
        return fitness
    return validate_section(
        FitnessConfig, {} if fitness is None else fitness, f"{SOURCE}: fitness", None
    )


def robot_params(
    robot: str | Path | RobotParams = DEFAULT_ROBOT,
    mass_kg: float | None = None,
    servo: str = "measured",
    moving_speed: int = 0,
) -> RobotParams:
    """The robot ``--robot`` names (a key of ``ROBOTS`` or a robot .toml), as ``simulate``
    builds it: the robot's 'vrep' mass preset unless ``mass_kg``, the servo model, then a
    robot file's identified parameters, then ``moving_speed`` on every servo.

    ``mass_kg`` and ``moving_speed`` are checked by ``simulate``'s own bounds
    (``SimulateOptions``: 0.1..10 kg, a whole 0..1023), also for a ``RobotParams``, which
    is returned as given.

    Args:
      robot: a robot name, a robot .toml file or a ``RobotParams``.
      mass_kg: total mass in kg (None: the robot's 'vrep' preset).
      servo: servo model, a key of ``robot.params.SERVO_MODELS``.
      moving_speed: AX-12 moving-speed register of every servo.

    Returns:
      The robot's parameters.

    Raises:
      InputError: one line naming the bad argument.
    """
    from evogait.robot.file import load_robot_file

    opts = simulate_options(mass_kg=mass_kg, moving_speed=moving_speed)
    if isinstance(robot, RobotParams):
        return robot
    name, rf = str(robot), None
    if name not in ROBOTS:
        if not (name.endswith(".toml") or Path(name).exists()):
            raise InputError(
                f"{name!r} is neither a robot ({', '.join(ROBOTS)}) nor a robot file (.toml)"
            )
        rf = load_robot_file(name)
        name = rf.robot
    if servo not in SERVO_MODELS:
        raise InputError(f"unknown servo model {servo!r}; choose one of: {', '.join(SERVO_MODELS)}")
    kg = ROBOTS[name].mass_presets_kg["vrep"] if opts.mass_kg is None else opts.mass_kg
    if rf is not None:
        params = rf.params(kg, servo_model=servo)
    else:
        params = RobotParams(mass_kg=kg, name=name, servo=SERVO_MODELS[servo])
    return replace(params, servo=replace(params.servo, moving_speed=opts.moving_speed))


def simulate_options(**values: Any) -> SimulateOptions:
    """``mass_kg``, ``moving_speed`` and ``duration_s`` checked as ``evogait simulate``
    checks ``--mass``, ``--moving-speed`` and ``--duration`` (``SimulateOptions``, strict:
    NaN, infinities, bools and fractional speeds are refused); None keeps a default.

    Args:
      **values: ``SimulateOptions`` field -> value (numpy scalars as their Python value).

    Returns:
      The checked options.

    Raises:
      InputError: a ``ConfigError``, one line ``BioloidWalkEnv: key: why, got value``.
    """
    data = {}
    for key, value in values.items():
        if value is None:
            continue
        data[key] = value.item() if isinstance(value, np.generic) else value
    return validate_section(SimulateOptions, data, SOURCE, None)
