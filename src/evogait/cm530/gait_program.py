"""Export a gait as a C program for the Robotis CM-530 (STM32F103) plus Makefile.

The program lives as real files in the package-data folder ``gait_project/``. It uses
the Robotis Embedded C Dynamixel API (fact sheet section 6) behind ``dxl_api.h``:
dxl_initialize, dxl_ping, dxl_read_word, dxl_write_byte, and the txpacket setters +
dxl_txrx_packet for a SYNC WRITE of goal position and moving speed per step. The gait is
a table of robot ticks from ``evogait.transfer.playback`` (the same plan live playback
sends), in ``gait_table.h``.

A file named ``NAME.in`` in the folder is a ``string.Template`` (``${field}``, the one
template syntax) exported as ``NAME`` with the fields of :func:`template_fields`; every
other file is exported byte for byte (less its balance lines with balance off, below).
``gait_main.c.in`` has its placeholders only in a comment and a string literal, so it
compiles as C as it stands (the program with balance on). Pins and registers:
fact sheet section 6 (USART1 remapped to PB6/PB7 at 1 Mbps, PB4/PB5 half-duplex
direction, 0x08003000 link address, vector table offset 0x3000) and the Robotis CM-530
examples (START button PB3, PLAY LED PB15, both active low; PC link USART3 on PB10/PB11
at 57600 bps).

Gyro balance (``evogait.balance``, off unless the gait's ``balance`` is enabled): the
program then also gets ``BALANCE_FILES``: ``balance.c`` + ``balance.h``, the law of
``balance.law`` in the same integers (shared with the steering program of
``cm530.steer_program``), ``balance_gains.h`` (the gains, filter and limit as constants) and
``gyro_cm530.c`` (the GS-12's X and Y outputs on ports 3 and 4, through the CM-530's
74HC4052 multiplexer into the STM32's 12-bit ADCs, shifted right by 2 to RoboPlus'
0..1023 as the Robotis e-manual's CM-530 examples do ("07 OLLO MOTOR POSITION": values
0..0x3FF); select lines and channels as tician/cm530's easy-functions ReadAnalog; the
AUX LED). The rest
values come from 10 readings 128 ms apart after the slow move, standing still; a rest
outside 230..270 is no gyro: no correction, and the terminal says so. While the gait
plays, each row's goals get the offsets the law decided at the previous row, and then
the same clamp to the calibration limits as every goal: an offset never takes a servo
outside its limits. The lines of the program that do this end in a ``/* balance */``
(C) or ``# balance`` (Makefile) comment: they are exported only with balance on, so a
project without balance is byte for byte the program without it. ``evogait play`` from
a PC cannot read the gyro (it sits on the CM-530's ports): only these programs balance.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from string import Template

import numpy as np

from evogait.atomic import write_tree_atomic
from evogait.balance.config import BalanceConfig
from evogait.balance.law import BALANCE_IDS, CHANNELS, GROUPS, REST_MAX, REST_MIN, SIGNS
from evogait.transfer.errors import HardwareError
from evogait.transfer.playback import (
    DEFAULT_STEP_MS,
    RAMP_SETTLE_MS,
    TICKS_PER_S_PER_SPEED_UNIT_X1000,
    GaitPlan,
    check_plan,
)

PROJECT_FILES = (
    "gait_main.c",
    "gait_table.h",
    "dxl_api.h",
    "board.h",
    "board_cm530.c",
    "startup_cm530.c",
    "cm530.ld",
    "Makefile",
    "README.md",
)
TEMPLATE_SUFFIX = ".in"
BALANCE_FILES = ("balance.h", "balance.c", "balance_gains.h", "gyro_cm530.c")
"""The gyro balance's files, exported (gait and steering program) with balance on only."""
BALANCE_LINE = re.compile(r"\s(/\* balance(: [^*]*)? \*/|# balance(: .*)?)$")
"""The end of a line that belongs to the gyro balance (C or Makefile comment)."""
CALIBRATION_MS = 128
"""Time between two of the start-up readings of the gyro (Robotis: 10 readings 0.128 s
apart; the count is ``sim.gyro.CALIBRATION_READINGS``)."""


def source_folder() -> Traversable:
    """The package-data folder with the program's sources and templates."""
    return resources.files("evogait.cm530") / "gait_project"


def _c_string(text: str) -> str:
    """Text safe inside a C string literal and comment (ASCII, no quotes or slashes)."""
    keep = "".join(
        ch if ch.isascii() and ch.isprintable() and ch not in '"\\*/' else "_" for ch in text
    )
    return keep[:60]


def _rows(values: np.ndarray, indent: str = "    ") -> str:
    return ",\n".join(indent + "{" + ", ".join(str(int(v)) for v in row) + "}" for row in values)


def _list(values: np.ndarray) -> str:
    return "{" + ", ".join(str(int(v)) for v in values) + "}"


def balance_on(balance: BalanceConfig | None) -> bool:
    """Whether a program is exported with the gyro balance."""
    return balance is not None and bool(balance.enabled)


def balance_lines(text: str, enabled: bool) -> str:
    """``text`` with its balance lines (``BALANCE_LINE``) kept, or dropped when not
    ``enabled``; every other byte as it is."""
    if enabled:
        return text
    lines = text.splitlines(keepends=True)
    return "".join(line for line in lines if not BALANCE_LINE.search(line.rstrip()))


def balance_fields(balance: BalanceConfig | None) -> dict[str, str]:
    """The ``${field}`` values of ``balance_gains.h.in``: the law's integer constants
    (``BalanceConfig.fixed()``) and its servos, channels and signs (``balance.law``);
    the defaults' when ``balance`` is None."""
    from evogait.sim.gyro import CALIBRATION_READINGS

    cfg = balance or BalanceConfig()
    law = cfg.fixed()
    group_of = {j: g for g, (_, ids) in GROUPS.items() for j in ids}
    return {
        "balance_gains": "/".join(f"{g:g}" for g in cfg.gains()),
        "balance_filter": f"{cfg.filter:g}",
        "balance_limit_ticks": str(law.limit),
        "balance_filter_q": str(law.filter_q),
        **{f"balance_{name}_q": str(g) for name, g in law.gains_q.items()},
        "balance_servo_ids": _list(np.asarray(BALANCE_IDS)),
        "balance_servo_channels": _list(
            np.asarray([CHANNELS.index(GROUPS[group_of[j]][0]) for j in BALANCE_IDS])
        ),
        "balance_servo_gains": "{"
        + ", \\\n    ".join(
            f"BALANCE_GAIN_{group_of[a].upper()}_Q, BALANCE_GAIN_{group_of[b].upper()}_Q"
            for a, b in zip(BALANCE_IDS[::2], BALANCE_IDS[1::2], strict=True)
        )
        + "}",
        "balance_servo_signs": _list(np.asarray([SIGNS[j] for j in BALANCE_IDS])),
        "balance_rest_min": str(REST_MIN),
        "balance_rest_max": str(REST_MAX),
        "balance_calibration_readings": str(CALIBRATION_READINGS),
        "balance_calibration_ms": str(CALIBRATION_MS),
    }


NO_PC_GYRO = (
    "`evogait play` (a gait played from a PC over a USB2Dynamixel/U2D2) cannot read the "
    "gyro: the GS-12 sits on the CM-530's ports, which the PC does not see, so it plays "
    "open loop. Only this program balances, unless a future bridge brings the readings "
    "to the PC."
)
"""What the READMEs say about ``play`` and the gyro."""


def _wrap(text: str, indent: str = "") -> str:
    import textwrap

    return textwrap.fill(text, 88, initial_indent=indent, subsequent_indent=" " * len(indent))


def balance_section(
    balance: BalanceConfig | None, rows: str, stand: str, when: str, bare: str
) -> str:
    """The README's "Gyro balance" section ("" with balance off, so the README is the
    same as without it).

    Args:
      balance: the law's settings.
      rows: how often the law steps (once per row: the rows' times).
      stand: where the robot stands still for the start-up readings.
      when: what the offsets are added to (the gait's rows, a gait's pieces).
      bare: what has no offsets (ramps, the ready pose).
    """
    if not balance_on(balance):
        return ""
    cfg, law = balance, balance.fixed()  # type: ignore[union-attr]
    steps = [
        "Fit a Robotis GS-12 gyro on the torso: its X output to port 3 and its Y output to "
        "port 4 (the Bioloid Premium wiring). The program reads port 3 as the pitch rate "
        "(rising as the torso's top tips forward) and port 4 as the roll rate (rising as "
        "it rolls to the right). Check your sensor: if the two are the other way round, "
        "build with `EXTRA_CFLAGS='-DBALANCE_PITCH_PORT=4 -DBALANCE_ROLL_PORT=3'`; if a "
        "reading falls where it should rise, export again with that channel's gains "
        "negated.",
        f"{stand} the robot must stand still for 1.3 s: the program averages "
        f"10 readings {CALIBRATION_MS} ms apart per channel for the rest values, as "
        "Robotis does, and prints them (`gyro: rest 251 248; balance on`); the AUX LED "
        f"lights. A rest outside {REST_MIN}..{REST_MAX} means no gyro is fitted: the "
        "terminal says `no gyro: rest ...; balance off`, the AUX LED stays dark and the "
        "walk plays without correction. (The newer GS-12, 300 at rest and 100..510, fails "
        "this test: the law is for the sensor that reads about 250 at rest and 45..455.)",
        f"{when}, the goals of servos 9, 10 (hip roll), 13, 14 (knees), 15, 16 (ankle "
        "pitch) and 17, 18 (ankle roll) get the law's offsets, decided from the reading "
        "one row earlier; then every goal is clamped into its calibration limits, so an "
        f"offset never takes a servo outside them (near a limit it is cut short). {bare} "
        "have no offsets.",
    ]
    lines = [
        "## Gyro balance",
        "",
        _wrap(
            "This program applies evogait's gyro balance law (`evogait.balance.law`, in the "
            "same integers as `evogait simulate --balance`): gains "
            f"{'/'.join(f'{g:g}' for g in cfg.gains())} ticks per ADC count (knee, ankle "
            f"pitch, hip roll, ankle roll), filter {cfg.filter:g}, offsets within "
            f"+-{law.limit} ticks, one step per row: {rows}."
        ),
        "",
        *(_wrap(text, f"{k}. ") for k, text in enumerate(steps, 1)),
        "",
        _wrap(NO_PC_GYRO),
        "",
        _wrap(
            "Files: `balance.c` + `balance.h` (the law, the start-up readings, the offsets), "
            "`balance_gains.h` (this export's constants), `gyro_cm530.c` (the analog ports "
            "through the CM-530's multiplexer, the AUX LED)."
        ),
        "",
        "",
    ]
    return "\n".join(lines)


def _rows_note(plan: GaitPlan) -> str:
    """The law's step in the gait program, against the simulator's control period."""
    from evogait.sim.servo import control_period

    row_ms = 1000.0 * plan.period_s / plan.num_steps
    sim_ms = 1000.0 * control_period(plan.period_s, DEFAULT_STEP_MS / 1000.0)
    if abs(row_ms - sim_ms) < 1e-6:
        return f"every {row_ms:.4g} ms, the simulator's control period for this gait"
    return (
        f"every {row_ms:.4g} ms, where the simulator steps this gait every {sim_ms:.4g} "
        "ms: the filter and the gains act per row, so check them in the simulator first"
    )


def template_fields(
    plan: GaitPlan, gait_name: str = "gait", balance: BalanceConfig | None = None
) -> dict[str, str]:
    """The ``${field}`` values of every template: the plan's table, timing, speeds, limits,
    and the gyro balance's constants (``balance_fields``) and README section.

    Servo IDs, their count and names come from the plan's robot (its calibration's).
    """
    cal, robot = plan.calibration, plan.robot
    columns = "\n".join(
        f" *   {sid:2d} {name}"
        for sid, name in zip(robot.servo_ids, robot.joint_names, strict=True)
    )
    return {
        "gait_name": _c_string(gait_name),
        "period_s": f"{plan.period_s:.6g}",
        "num_steps": str(plan.num_steps),
        "mean_step_ms": f"{plan.delays_ms.mean():.1f}",
        "period_ms": str(int(plan.delays_ms.sum())),
        "speed": str(plan.speed),
        "speed_cap": str(cal.speed_cap),
        "ramp_speed": str(cal.ramp_speed),
        "ramp_settle_ms": str(RAMP_SETTLE_MS),
        "ticks_per_s_per_speed_unit_x1000": str(TICKS_PER_S_PER_SPEED_UNIT_X1000),
        "calibration": cal.source,  # the README is not C
        "calibration_c": _c_string(cal.source),
        "num_servos": str(robot.num_servos),
        "servo_columns": columns,
        "servo_ids": _list(np.asarray(robot.servo_ids)),
        "min_ticks": _list(np.asarray(cal.lower)),
        "max_ticks": _list(np.asarray(cal.upper)),
        "step_ms": _list(plan.delays_ms),
        "goal_rows": _rows(plan.ticks),
        **balance_fields(balance),
        "balance_section": balance_section(
            balance,
            _rows_note(plan),
            "After the slow move to the first pose",
            "While the gait plays, in each row",
            "The move to the first pose and the wait before the gait",
        ),
    }


def render(folder: Traversable, name: str, fields: dict[str, str], balance: bool) -> str:
    """One exported file: ``NAME.in`` substituted, else ``NAME`` as it is; its balance
    lines kept only with ``balance``."""
    template = folder / (name + TEMPLATE_SUFFIX)
    if template.is_file():
        text = Template(template.read_text(encoding="utf-8")).substitute(fields)
    else:
        text = (folder / name).read_text(encoding="utf-8")
    return balance_lines(text, balance)


def cm530_project_files(
    plan: GaitPlan, gait_name: str = "gait", balance: BalanceConfig | None = None
) -> dict[str, str]:
    """File name -> text of the whole CM-530 project for a plan (with the gyro balance's
    files when ``balance`` is enabled)."""
    on = balance_on(balance)
    fields = template_fields(plan, gait_name, balance)
    names = PROJECT_FILES + (BALANCE_FILES if on else ())
    return {name: render(source_folder(), name, fields, on) for name in names}


def write_cm530_project(
    plan: GaitPlan,
    out_dir: str | os.PathLike[str],
    gait_name: str = "gait",
    force: bool = False,
    balance: BalanceConfig | None = None,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Write the CM-530 project into ``out_dir`` (all files or none).

    Args:
      plan: the gait's plan (make_plan), already checked against the limits.
      out_dir: destination folder; created if missing.
      gait_name: shown in comments and on the PC terminal.
      force: replace files of the same names in an existing folder.
      balance: the gyro balance (None or not enabled: the program without it, byte for
        byte).
      inputs: the files the command read; no file of the project may be one of them.

    Returns:
      The folder. Raises OutputExistsError if it holds project files and not force,
      LimitError (nothing written) if the plan fails check_plan.
    """
    check_plan(plan)  # whatever made the plan: no unsafe value reaches the table
    if plan.delays_ms.max() > 0xFFFF:
        raise HardwareError(
            f"a step of {plan.delays_ms.max()} ms does not fit the program's 16-bit step "
            "times: use a smaller `step_ms`"
        )
    files = cm530_project_files(plan, gait_name, balance)
    return write_tree_atomic(out_dir, files, force=force, inputs=inputs)
