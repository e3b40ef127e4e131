"""Options and output helpers shared by the command modules (one definition each)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple, NoReturn

import click

from evogait.checks import parse_number, shown_value
from evogait.errors import InputError
from evogait.evaluate.config import MAX_WORKERS
from evogait.robot import DEFAULT_ROBOT, ROBOTS
from evogait.robot.file import RobotFile, RobotModel, load_robot_file
from evogait.robot.params import PRESETS_KG, SERVO_MODELS, RobotParams
from evogait.sim.config import MAX_CYCLES


class Number(click.ParamType):
    """The one parser of every numeric flag: a finite int or float within its bounds.

    click's ``float`` and ``FloatRange`` accept ``nan`` (and ``inf`` for ``float``), and
    NaN passes every range comparison; a flag of this type is refused with one line
    (exit 2) before the command does anything, a port or a run directory included. The
    parsing is ``checks.parse_number``, which the library (the Gymnasium environment)
    calls for its own arguments.
    """

    def __init__(self, kind: type = float, lo: float | None = None, hi: float | None = None):
        self.kind, self.lo, self.hi = kind, lo, hi
        self.name = kind.__name__

    def __repr__(self) -> str:
        return f"Number({self.name}, {self.lo}, {self.hi})"

    def convert(self, value, param, ctx):  # noqa: ANN001, ANN201 - click's signature
        try:
            return parse_number(value, self.kind, self.lo, self.hi)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


FLOAT = Number(float)
"""Any finite float."""
INT = Number(int, -(2**31), 2**31 - 1)
"""A whole number the library bounds further (32-bit, so no 400-digit number reaches it)."""
COUNT = Number(int, 1, 1_000_000)
"""A count: 1 .. 10^6."""
SEED = Number(int, 0, 2**63 - 1)
"""A root seed: 0 .. 2^63 - 1 (a run config's ``seed``)."""


allow_pickle_option = click.option(
    "--allow-pickle",
    is_flag=True,
    help="Also read pickle checkpoints of evogait <= 0.1 (unpickling can run code: "
    "only for run directories from a source you trust).",
)


def mass_option(help_text: str):  # noqa: ANN201 - a click decorator
    """``--mass`` in kg (float, default None); what None means differs per command."""
    return click.option("--mass", type=Number(float, 0.0), default=None, help=help_text)


def cycles_option(default: int = 5, help_text: str = "Gait cycles to play."):  # noqa: ANN201
    """``--cycles``: how many gait cycles to play or simulate."""
    return click.option(
        "--cycles",
        type=Number(int, 0, MAX_CYCLES),
        default=default,
        show_default=True,
        help=help_text,
    )


def warn(line: str) -> None:
    """A warning as one stderr line ``evogait: warning: ...``."""
    click.echo(f"evogait: warning: {line}", err=True)


# Flags of model/simulate and the SimulateOptions fields that bound them.
OPTION_KEYS = {
    "mass": "mass_kg",
    "cycles": "num_cycles",
    "moving_speed": "moving_speed",
    "duration": "duration_s",
}


def options(**flags):
    """The flags validated by the same bounds as a run config (evolve.config_bounds)."""
    from evogait.evolve.simulate_options import parse_options

    data = {OPTION_KEYS[k]: v for k, v in flags.items() if v is not None}
    labels = {OPTION_KEYS[k]: "--" + k.replace("_", "-") for k in flags}
    return parse_options(data, labels)


class RobotChoice(NamedTuple):
    """What ``--robot`` named: a registry robot, or a robot file and its base robot."""

    name: str
    """The robot (a key of ``evogait.robot.ROBOTS``)."""
    file: RobotFile | None = None
    """The robot file given, None for a registry name."""

    @property
    def model(self) -> RobotModel:
        """The file's identified parameters; empty for a registry name."""
        return RobotModel() if self.file is None else self.file.model


def _exists(path: str) -> bool:
    """Path(path).exists(), False for a name no path can have (too long, say)."""
    try:
        return Path(path).exists()
    except (OSError, ValueError):
        return False


class RobotType(click.ParamType):
    """A registry robot name or the path of a robot file (TOML, robot/file.py)."""

    name = "ROBOT|FILE.toml"

    def convert(self, value, param, ctx):  # noqa: ANN001, ANN201 - click's signature
        if isinstance(value, RobotChoice):
            return value
        if value in ROBOTS:
            return RobotChoice(value)
        if value.endswith(".toml") or _exists(value):
            try:
                rf = load_robot_file(value)
            except InputError as exc:
                self.fail(str(exc), param, ctx)
            return RobotChoice(rf.robot, rf)
        self.fail(
            f"{shown_value(value)} is neither a robot ({', '.join(ROBOTS)}) nor a robot file "
            "(.toml)",
            param,
            ctx,
        )


def robot_params(
    mass: float | None,
    preset_name: str | None,
    robot: RobotChoice | str = DEFAULT_ROBOT,
    servo: str = "measured",
) -> RobotParams:
    """The robot of --robot at the mass of --mass or --preset (default: its vrep preset),
    with the servo model of --servo, then a robot file's identified parameters."""
    choice = robot if isinstance(robot, RobotChoice) else RobotChoice(robot)
    presets = ROBOTS[choice.name].mass_presets_kg
    if mass is not None and preset_name is not None:
        raise InputError("give either --mass or --preset, not both")
    if preset_name is not None:
        if preset_name not in presets:
            raise InputError(
                f"unknown preset {shown_value(preset_name)}; choose one of: {', '.join(presets)}"
            )
        kg = presets[preset_name]
    else:
        kg = presets["vrep"] if mass is None else options(mass=mass).mass_kg
    if choice.file is not None:
        return choice.file.params(kg, servo_model=servo)
    return RobotParams(mass_kg=kg, name=choice.name, servo=SERVO_MODELS[servo])


servo_option = click.option(
    "--servo",
    type=click.Choice(list(SERVO_MODELS)),
    default="measured",
    show_default=True,
    help="Servo model: the AX-12 from its measurements, or the formula servo of runs "
    "made before them.",
)


mass_option_kg = mass_option("Total robot mass in kg.")
preset_option = click.option(
    "--preset",
    "preset_name",
    default=None,
    help=f"Mass preset: {', '.join(f'{k} ({v} kg)' for k, v in PRESETS_KG.items())}. "
    "Default: vrep.",
)
ROBOT_HELP = (
    f"Robot model: a name ({', '.join(ROBOTS)}) or a robot file (.toml: a robot with "
    "identified parameters, e.g. from evogait identify)."
)
robot_option = click.option(
    "--robot", type=RobotType(), default=DEFAULT_ROBOT, show_default=True, help=ROBOT_HELP
)
RANGES_HELP = (
    "TOML/JSON [randomise] table, or named ranges: default, field (what a real Type A "
    "may be: experiments/ranges/field.toml). Default: default."
)
ranges_option = click.option("--ranges", "ranges_file", default=None, help=RANGES_HELP)
"""``--ranges NAME|FILE``, read by ``robust.config.resolve_ranges`` in every command."""
workers_option = click.option(
    "--workers",
    type=Number(int, 1, MAX_WORKERS),
    default=None,
    help="Threads, processes or Ray actors.",
)


# ------------------------------------------------------- argparse (benchmark scripts)
class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse for the benchmark scripts: a bad argument is one line on stderr, exit 2
    (argparse would print its usage first)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def argparse_number(kind: type, lo: float | None = None, hi: float | None = None) -> Callable:
    """An argparse ``type=`` that parses as ``Number`` (finite, whole where meant, in
    bounds), so the scripts refuse what the commands refuse."""
    parser = Number(kind, lo, hi)

    def parse(text: str) -> Any:
        try:
            return parser.convert(text, None, None)
        except click.BadParameter as exc:
            raise argparse.ArgumentTypeError(exc.message) from None

    parse.__name__ = kind.__name__  # argparse names the type in its message
    return parse
