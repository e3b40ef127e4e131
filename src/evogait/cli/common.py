"""Options and output helpers shared by the command modules (one definition each)."""

from __future__ import annotations

import click

from evogait.errors import InputError
from evogait.robot import DEFAULT_ROBOT, ROBOTS
from evogait.robot.params import PRESETS_KG, SERVO_MODELS, RobotParams

allow_pickle_option = click.option(
    "--allow-pickle",
    is_flag=True,
    help="Also read pickle checkpoints of evogait <= 0.1 (unpickling can run code: "
    "only for run directories from a source you trust).",
)


def mass_option(help_text: str):  # noqa: ANN201 - a click decorator
    """``--mass`` in kg (float, default None); what None means differs per command."""
    return click.option("--mass", type=float, default=None, help=help_text)


def cycles_option(default: int = 5, help_text: str = "Gait cycles to play."):  # noqa: ANN201
    """``--cycles``: how many gait cycles to play or simulate."""
    return click.option("--cycles", type=int, default=default, show_default=True, help=help_text)


def warn(line: str) -> None:
    """A warning as one stderr line ``evogait: warning: ...``."""
    click.echo(f"evogait: warning: {line}", err=True)


# Flags of model/simulate and the SimulateOptions fields that bound them.
OPTION_KEYS = {"mass": "mass_kg", "cycles": "num_cycles", "moving_speed": "moving_speed"}


def options(**flags):
    """The flags validated by the same bounds as a run config (evolve.config)."""
    from evogait.evolve.config import parse_options

    data = {OPTION_KEYS[k]: v for k, v in flags.items() if v is not None}
    labels = {OPTION_KEYS[k]: "--" + k.replace("_", "-") for k in flags}
    return parse_options(data, labels)


def robot_params(
    mass: float | None,
    preset_name: str | None,
    robot: str = DEFAULT_ROBOT,
    servo: str = "measured",
) -> RobotParams:
    """The robot of --robot at the mass of --mass or --preset (default: its vrep preset),
    with the servo model of --servo."""
    presets = ROBOTS[robot].mass_presets_kg
    if mass is not None and preset_name is not None:
        raise InputError("give either --mass or --preset, not both")
    if preset_name is not None:
        if preset_name not in presets:
            raise InputError(f"unknown preset {preset_name!r}; choose one of: {', '.join(presets)}")
        kg = presets[preset_name]
    else:
        kg = presets["vrep"] if mass is None else options(mass=mass).mass_kg
    return RobotParams(mass_kg=kg, name=robot, servo=SERVO_MODELS[servo])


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
robot_option = click.option(
    "--robot",
    type=click.Choice(list(ROBOTS)),
    default=DEFAULT_ROBOT,
    show_default=True,
    help="Robot model (evogait.robot.ROBOTS).",
)
workers_option = click.option(
    "--workers", type=int, default=None, help="Threads, processes or Ray actors."
)
