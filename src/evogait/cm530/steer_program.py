"""Export a steering set as a CM-530 program that the RC-100 remote drives.

Every gait of the set is cut into the pieces of ``steer.pieces`` (entry, fade in, loop,
fade out, exit: what the simulator plays for the same switch), each piece sampled at
the plan's step (``sample``) and rounded to robot ticks through the calibration and the
safety gate (``to_ticks`` -> ``playback.check_commands``). The rows go into one const table
in flash (``steer_table.h``) with each piece's first row and row count; one moving
speed for every row (the speed cap or ``speed``, and the ramps of the pieces plan for
that speed).

The program (``steer_project/steer_main.c.in``) reads the RC-100's buttons through the
Robotis Zigbee API (``zgb_initialize``, ``zgb_rx_check``, ``zgb_rx_data``; fact sheet
section 11: U=1, D=2, L=4, R=8) and plays ``BUTTON_ROLES``: a gait's entry and fade in,
its loop while its buttons are held, its fade out and exit when they change; no button
ends the walk in the ready pose. Bus, limits, speed cap, START and torque off are those
of the gait program (``cm530.gait_program``), whose board files it shares (``SHARED_FILES``).
The steering files live in their own package-data folder ``steer_project/`` so the gait
project's folder keeps exactly the gait program's files.

With the gyro balance on, the gait program's ``BALANCE_FILES`` come along (the one C
law, ``gait_project/balance.c``): the offsets are added while a gait's fade in, loop
and fade out play, each fade in starting the law afresh; the entry and exit ramps and
the ready pose have none. The balance lines of ``steer_main.c.in`` and the Makefile
(``cm530.BALANCE_LINE``) are exported only then: with balance off the program is byte for
byte the one without it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

import numpy as np

from evogait.atomic import write_tree_atomic
from evogait.balance.config import BalanceConfig
from evogait.cm530.gait_program import (
    BALANCE_FILES,
    _c_string,
    _list,
    _rows,
    balance_fields,
    balance_on,
    balance_section,
    render,
    source_folder,
)
from evogait.steer.gaitset import ROLES, GaitSet
from evogait.steer.pieces import PIECES, sample, set_pieces, to_ticks
from evogait.steer.timeline import ready_pose, speed_cap_rad_s
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import (
    DEFAULT_STEP_MS,
    RAMP_SETTLE_MS,
    TICKS_PER_S_PER_SPEED_UNIT_X1000,
    check_commands,
    check_speed,
    keyframe_speed_shortfall,
)

RC100_U, RC100_D, RC100_L, RC100_R = 1, 2, 4, 8
"""RC-100 button values (fact sheet section 11); held buttons send their sum."""
BUTTON_ROLES: dict[int, str] = {
    RC100_U: "forward",
    RC100_D: "backward",
    RC100_L: "turn-left",
    RC100_R: "turn-right",
    RC100_D | RC100_L: "side-left",
    RC100_D | RC100_R: "side-right",
    RC100_U | RC100_L: "turn-left",
    RC100_U | RC100_R: "turn-right",
}
"""Direction buttons held -> the role played; every other combination (none, U+D, L+R,
three or four) ends the walk. U+L / U+R turn, as Robotis' Premium programs do."""
NO_ROLE = 255
"""``STEER_BUTTON_ROLE`` entry of a combination that plays no gait."""
STEER_FILES = (
    "steer_main.c",
    "steer_table.h",
    "rc100_api.h",
    "zgb_hal_cm530.c",
    "Makefile",
    "README.md",
)
"""The steering program's own files, in ``steer_project/``."""
SHARED_FILES = ("dxl_api.h", "board.h", "board_cm530.c", "startup_cm530.c", "cm530.ld")
"""Files of the gait project (``gait_project/``) the steering program uses as they are."""
PROJECT_FILES = STEER_FILES + SHARED_FILES
MAX_ROWS = 8192
"""Most rows of the whole table (38 bytes each with 18 servos: about 300 KB of flash)."""
MAX_STEP_MS = 0xFFFF
"""A row's wait must fit the program's 16-bit waits."""


def steer_folder() -> Traversable:
    """The package-data folder with the steering program's sources and templates."""
    return resources.files("evogait.cm530") / "steer_project"


@dataclass(frozen=True, eq=False)
class SteerTables:
    """A steering set sampled for the robot: every piece's rows, one table.

    Attributes:
      goals: (num_rows, num_servos) int robot ticks, pieces in ROLES x PIECES order.
      delays_ms: (num_rows,) int wait after sending row j, in ms.
      first: (num_roles, num_pieces) first row of each piece.
      rows: (num_roles, num_pieces) rows of each piece.
      ready: (num_servos,) ticks of the ready pose (the exits' end, the entries' start).
      speed: moving speed of every row.
      step_ms: the wanted step.
      durations_s: (num_roles, num_pieces) length of each piece in s.
      calibration: limits, speed cap, ramp speed, robot.
      sources: role -> where its gait came from.
      name: the set's name.
    """

    goals: np.ndarray
    delays_ms: np.ndarray
    first: np.ndarray
    rows: np.ndarray
    ready: np.ndarray
    speed: int
    step_ms: float
    durations_s: np.ndarray
    calibration: Calibration
    sources: dict[str, str]
    name: str

    @property
    def num_rows(self) -> int:
        return int(self.goals.shape[0])

    def piece(self, role: str, piece: str) -> tuple[np.ndarray, np.ndarray]:
        """(ticks (n, num_servos), delays_ms (n,)) of one role's piece."""
        r, p = ROLES.index(role), PIECES.index(piece)
        start = int(self.first[r, p])
        end = start + int(self.rows[r, p])
        return self.goals[start:end], self.delays_ms[start:end]

    @property
    def table_bytes(self) -> int:
        """Bytes of the const tables in flash (goals, waits, limits, indexes, button map)."""
        num_servos = self.goals.shape[1]
        return (
            self.goals.size * 2
            + self.delays_ms.size * 2
            + num_servos * (1 + 2 + 2 + 2)  # IDs, min, max, ready
            + self.first.size * 2 * 2
            + 16
        )

    def shortfall(self) -> str | None:
        """The worst row a servo at the row speed cannot reach in time, or None: each
        role's pieces played through (entry .. exit, then the ready pose)."""
        robot = self.calibration.spec
        for r, role in enumerate(ROLES):
            start, end = int(self.first[r, 0]), int(self.first[r, -1] + self.rows[r, -1])
            ticks = np.vstack([self.goals[start:end], self.ready[None, :]])
            waits = np.append(self.delays_ms[start:end], 1)  # the ready pose is held
            gaps_s = np.roll(waits, 1) / 1000.0
            text = keyframe_speed_shortfall(
                ticks, gaps_s, self.speed, f"but the program runs at {self.speed}", robot
            )
            if text:
                return f"{role}: {text}"
        return None


def piece_delays_ms(duration_s: float, num_rows: int) -> np.ndarray:
    """Whole-ms waits of ``num_rows`` even rows over ``duration_s`` (they add up to its
    length rounded to 1 ms, as the gait plan's do)."""
    edges = np.floor(np.arange(num_rows + 1) * (duration_s * 1000.0) / num_rows + 0.5)
    return np.diff(edges).astype(int)


def steer_tables(
    gaits: GaitSet,
    calibration: Calibration,
    speed: int | None = None,
    step_ms: float | None = None,
) -> SteerTables:
    """Sample every piece of the set and check it: the program's table.

    Args:
      gaits: the steering set (all of ROLES).
      calibration: the calibration of the set's robot (another robot's is refused).
      speed: moving speed of every row; None means the calibration's speed cap. The
        pieces' ramps plan for it.
      step_ms: wanted time between rows in ms (None: the plan's 24 ms).

    Returns:
      The tables. Raises LimitError naming role, piece, servo and time for a target
      outside the limits, HardwareError for a bad speed or step or a table too large.
    """
    calibration.check_robot(gaits.spec)
    speed = calibration.speed_cap if speed is None else int(speed)
    check_speed(speed, calibration)
    step_ms = float(DEFAULT_STEP_MS if step_ms is None else step_ms)
    if not (math.isfinite(step_ms) and step_ms >= 1):
        raise HardwareError(f"`step_ms` must be at least 1 ms, got {step_ms:g}")
    pieces = set_pieces(gaits, speed_cap_rad_s(speed))
    goals, delays = [], []
    first = np.zeros((len(ROLES), len(PIECES)), dtype=int)
    rows = np.zeros_like(first)
    durations = np.zeros(first.shape)
    for r, role in enumerate(ROLES):
        for p, name in enumerate(PIECES):
            piece = pieces[role].piece(name)
            times, targets = sample(piece, step_ms / 1000.0)
            try:
                ticks = to_ticks(targets, calibration, times)
            except LimitError as err:
                raise LimitError(f"{role} {name.replace('_', ' ')}: {err}") from None
            waits = piece_delays_ms(piece.duration_s, len(times))
            if waits.min() < 1 or waits.max() > MAX_STEP_MS:
                raise HardwareError(
                    f"{role} {name}: rows of {waits.min()}..{waits.max()} ms; a row waits "
                    f"1..{MAX_STEP_MS} ms: change `step_ms`"
                )
            first[r, p] = sum(len(g) for g in goals)
            rows[r, p] = len(ticks)
            durations[r, p] = piece.duration_s
            goals.append(ticks)
            delays.append(waits)
    table = np.vstack(goals)
    if len(table) > MAX_ROWS:
        raise HardwareError(
            f"the set needs {len(table)} rows at {step_ms:g} ms; the program holds at most "
            f"{MAX_ROWS}: raise `step_ms`"
        )
    check_commands(table, speed, calibration)  # the speed of every row, once more the limits
    ready = to_ticks(ready_pose(gaits.spec)[None, :], calibration)[0]
    return SteerTables(
        goals=table,
        delays_ms=np.concatenate(delays),
        first=first,
        rows=rows,
        ready=ready,
        speed=speed,
        step_ms=step_ms,
        durations_s=durations,
        calibration=calibration,
        sources=dict(gaits.sources),
        name=gaits.name,
    )


def button_table() -> list[int]:
    """``STEER_BUTTON_ROLE``: U/D/L/R bits (0..15) -> role index or NO_ROLE."""
    return [ROLES.index(BUTTON_ROLES[b]) if b in BUTTON_ROLES else NO_ROLE for b in range(16)]


def _button_name(bits: int) -> str:
    return "+".join(n for n, v in zip("UDLR", (1, 2, 4, 8), strict=True) if bits & v)


def template_fields(tables: SteerTables, balance: BalanceConfig | None = None) -> dict[str, str]:
    """The ``${field}`` values of the steering templates (the README's gyro balance
    section included)."""
    cal, robot = tables.calibration, tables.calibration.spec
    columns = "\n".join(
        f" *   {sid:2d} {name}"
        for sid, name in zip(robot.servo_ids, robot.joint_names, strict=True)
    )
    role_lines = "\n".join(
        f" *   {r} {role}: {', '.join(str(int(n)) for n in tables.rows[r])}"
        f" ({_c_string(tables.sources.get(role, ''))})"
        for r, role in enumerate(ROLES)
    )
    goal_blocks, step_blocks = [], []
    for r, role in enumerate(ROLES):
        for p, name in enumerate(PIECES):
            ticks, waits = tables.piece(role, name)
            start, last = int(tables.first[r, p]), int(tables.first[r, p]) + len(ticks) - 1
            label = f"    /* {role} {name.replace('_', ' ')}: rows {start}..{last} */"
            goal_blocks.append(label + "\n" + _rows(ticks))
            step_blocks.append(label + "\n    " + ", ".join(str(int(w)) for w in waits))
    buttons = "\n".join(
        f"| {_button_name(bits)} | {role} |" for bits, role in sorted(BUTTON_ROLES.items())
    )
    return {
        "set_name": _c_string(tables.name),
        "num_servos": str(robot.num_servos),
        "num_roles": str(len(ROLES)),
        "num_rows": str(tables.num_rows),
        "step_ms": f"{tables.step_ms:g}",
        "speed": str(tables.speed),
        "speed_cap": str(cal.speed_cap),
        "ramp_speed": str(cal.ramp_speed),
        "ramp_settle_ms": str(RAMP_SETTLE_MS),
        "poll_ms": str(max(1, int(round(tables.step_ms)))),
        "ticks_per_s_per_speed_unit_x1000": str(TICKS_PER_S_PER_SPEED_UNIT_X1000),
        "calibration": cal.source,  # the README is not C
        "calibration_c": _c_string(cal.source),
        "servo_columns": columns,
        "role_lines": role_lines,
        "servo_ids": _list(np.asarray(robot.servo_ids)),
        "min_ticks": _list(np.asarray(cal.lower)),
        "max_ticks": _list(np.asarray(cal.upper)),
        "ready_ticks": _list(tables.ready),
        "role_names": "{" + ", ".join(f'"{role}"' for role in ROLES) + "}",
        "button_roles": _list(np.asarray(button_table())),
        "first_rows": ",\n".join("    " + _list(row) for row in tables.first),
        "count_rows": ",\n".join("    " + _list(row) for row in tables.rows),
        "step_rows": ",\n".join(step_blocks),
        "goal_rows": ",\n".join(goal_blocks),
        "table_bytes": str(tables.table_bytes),
        "role_summary": "; ".join(
            f"{role} {tables.sources.get(role, '')} ({int(tables.rows[r].sum())} rows)"
            for r, role in enumerate(ROLES)
        ),
        "button_lines": buttons,
        "balance_section": balance_section(
            balance,
            f"every row, about {tables.step_ms:g} ms (the simulator's control period is "
            "a gait's cycle cut into rows of about 24 ms)",
            "After the slow move to the ready pose",
            "While a gait's fade in, loop and fade out play (each fade in starts the law afresh)",
            "The entry and exit ramps and the ready pose",
        ),
    }


def cm530_set_project_files(
    tables: SteerTables, balance: BalanceConfig | None = None
) -> dict[str, str]:
    """File name -> text of the whole steering project (with the gyro balance's files when
    ``balance`` is enabled)."""
    on = balance_on(balance)
    fields = {**template_fields(tables, balance), **balance_fields(balance)}
    shared = SHARED_FILES + (BALANCE_FILES if on else ())
    files = {}
    for folder, names in ((steer_folder(), STEER_FILES), (source_folder(), shared)):
        for name in names:
            files[name] = render(folder, name, fields, on)
    return files


def write_cm530_set_project(
    gaits: GaitSet,
    calibration: Calibration,
    out: str | os.PathLike[str],
    *,
    speed: int | None,
    step_ms: float | None,
    force: bool,
    balance: BalanceConfig | None = None,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> tuple[Path, str]:
    """Write the steering program for ``gaits`` into folder ``out`` (all files or none).

    Args:
      gaits: the steering set.
      calibration: the calibration of its robot.
      out: destination folder; created if missing.
      speed: moving speed of every row (None: the calibration's speed cap).
      step_ms: wanted time between rows (None: 24 ms).
      force: replace files of the same names in an existing folder.
      balance: the gyro balance (None or not enabled: the program without it).
      inputs: the files the command read besides the set's own (``GaitSet.files``); no
        file of the project may be one of them.

    Returns:
      (the folder, a one-line summary). Raises OutputExistsError, OutputError,
      LimitError or WriteError (nothing written).
    """
    tables = steer_tables(gaits, calibration, speed, step_ms)
    files = cm530_set_project_files(tables, balance)
    folder = write_tree_atomic(out, files, force=force, inputs=[*gaits.files, *inputs])
    per_role = ", ".join(f"{role} {int(tables.rows[r].sum())}" for r, role in enumerate(ROLES))
    summary = (
        f"steering set {tables.name}, {tables.num_rows} rows ({per_role}), "
        f"{tables.table_bytes} bytes of tables in flash, moving speed {tables.speed}"
        f"{'; gyro balance on' if balance_on(balance) else ''}; see {folder}/README.md"
    )
    return folder, summary
