"""The CM-530 steering program of a set: its tables are the set's pieces through the
safety gate; run on the host against the recording bus double (dxl_double.c) and a
scripted RC-100 (rc100_double.c) it sends exactly those pieces in the order the buttons
ask for; it stops with torque off; it builds for the Cortex-M3 with gcc-arm-none-eabi."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from string import Template

import numpy as np
import pytest
from cm530_build import ARM_CC, HERE, HOST_CC, HOST_FLAGS, run_program, sync_writes

from evogait.cm530.gait_program import TEMPLATE_SUFFIX, balance_lines, source_folder
from evogait.cm530.steer_program import (
    BUTTON_ROLES,
    NO_ROLE,
    PROJECT_FILES,
    SHARED_FILES,
    STEER_FILES,
    button_table,
    steer_folder,
    steer_tables,
    template_fields,
    write_cm530_set_project,
)
from evogait.outputs import OutputExistsError
from evogait.robot.bioloid_a.constants import READY_POSE_TICKS
from evogait.steer.gaitset import ROLES, builtin_set, load_set
from evogait.steer.pieces import PIECES, sample, set_pieces, to_ticks
from evogait.steer.timeline import mean_pose, ramp_duration, speed_cap_rad_s
from evogait.transfer.calibration import DEFAULT_SPEED_CAP, Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import RAMP_SETTLE_MS, ramp_duration_ms, ramp_speeds

STEER = Path(str(steer_folder()))
STOCK = Path(__file__).parents[1] / "data" / "stock_typea" / "typea_loops.mtn"
CAP = DEFAULT_SPEED_CAP
U, D, L, R = 1, 2, 4, 8
WRAP = "-Wl,--wrap=mDelay,--wrap=board_start_pressed,--wrap=dxl_get_result"
needs_cc = pytest.mark.skipif(HOST_CC is None, reason="no host C compiler (cc)")


@pytest.fixture(scope="module")
def gaits():
    return builtin_set()


@pytest.fixture(scope="module")
def tables(gaits):
    return steer_tables(gaits, Calibration())


@pytest.fixture(scope="module")
def folder(tmp_path_factory, gaits):
    out, summary = write_cm530_set_project(
        gaits, Calibration(), tmp_path_factory.mktemp("fw") / "steer", speed=None,
        step_ms=None, force=False,
    )  # fmt: skip
    assert summary == (
        "steering set builtin, 816 rows (forward 101, backward 131, turn-left 131, turn-right "
        f"140, side-left 155, side-right 158), 31270 bytes of tables in flash, moving speed {CAP}; "
        f"see {out}/README.md"
    )
    return out


def build_steer(folder: Path, exe: Path, *defines: str) -> Path:
    """steer_main.c + the bus/board double + the scripted remote, on the host."""
    subprocess.run(
        [HOST_CC, *HOST_FLAGS, "-DSTEER_WAIT_FOR_START=0", *defines, f"-I{folder}",
         "-x", "c", str(folder / "steer_main.c"), "-x", "none", str(HERE / "dxl_double.c"),
         str(HERE / "rc100_double.c"), WRAP, "-o", str(exe)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    return exe


@pytest.fixture(scope="module")
def exe(tmp_path_factory, folder):
    return build_steer(folder, tmp_path_factory.mktemp("host") / "steer_host")


def ms(tables, role: str, *pieces: str) -> int:
    """Length in ms of the named pieces of a role (their waits)."""
    return sum(int(tables.piece(role, p)[1].sum()) for p in pieces)


def played(tables, plan: list[tuple[str, int]]) -> tuple[np.ndarray, np.ndarray]:
    """(goal rows, waits) of each (role, loops) walked in turn: entry, fade in, loops x
    loop, fade out, exit."""
    goals, waits = [], []
    for role, loops in plan:
        for piece in ["entry", "fade_in"] + ["loop"] * loops + ["fade_out", "exit"]:
            g, w = tables.piece(role, piece)
            goals.append(g)
            waits.append(w)
    return np.vstack(goals), np.concatenate(waits)


def waits_after_syncs(calls: list[list[str]]) -> list[int]:
    """The wait that follows each sync write."""
    out, pending = [], False
    for call in calls:
        if call[0] == "sync":
            assert not pending, "two sync writes without a wait"
            pending = True
        elif call[0] == "delay" and pending:
            out.append(int(call[1]))
            pending = False
    return out


def torque_off(calls: list[list[str]]) -> list[list[str]]:
    return [c[1:] for c in calls if c[0] == "write_byte"]


TORQUE_OFF = [["254", "24", "0"]] + [[str(i), "24", "0"] for i in range(1, 19)]
RAMP_MS = ramp_duration_ms(np.full(18, 512), np.asarray(READY_POSE_TICKS), 60) + RAMP_SETTLE_MS
"""The first wait: the move from the double's present pose (512 each) to the ready pose."""


def check_safe(syncs: list[np.ndarray], cal: Calibration) -> None:
    rows = np.stack(syncs)
    assert (rows[:, :, 0] == np.arange(1, 19)).all()
    assert (rows[:, :, 1] >= np.asarray(cal.lower)).all()
    assert (rows[:, :, 1] <= np.asarray(cal.upper)).all()
    assert (rows[:, :, 2] >= 1).all() and (rows[:, :, 2] <= cal.speed_cap).all()


def test_tables_are_the_pieces_sampled_through_the_safety_gate(gaits, tables):
    cal = Calibration()
    pieces = set_pieces(gaits, speed_cap_rad_s(CAP))
    assert tables.speed == CAP and tables.num_rows == 816
    assert (tables.ready == READY_POSE_TICKS).all()  # page 31 through the default calibration
    row = 0
    for r, role in enumerate(ROLES):
        mean = to_ticks(mean_pose(gaits[role])[None, :], cal)[0]
        for p, name in enumerate(PIECES):
            piece = pieces[role].piece(name)
            times, targets = sample(piece, 0.024)
            ticks, waits = tables.piece(role, name)
            assert tables.first[r, p] == row  # pieces one after another, ROLES x PIECES
            row += len(ticks)
            assert len(ticks) == max(1, int(np.floor(piece.duration_s / 0.024 + 0.5)))
            assert (ticks == to_ticks(targets, cal, times)).all()
            # whole-ms waits adding up to the piece's length, each within 1 ms of the step
            assert abs(int(waits.sum()) - piece.duration_s * 1000) <= 0.5
            assert (np.abs(waits - piece.duration_s * 1000 / len(ticks)) < 1).all()
        entry, fade_in, loop, fade_out, exit_ = (tables.piece(role, n)[0] for n in PIECES)
        assert (entry[0] == tables.ready).all() and (exit_[0] == mean).all()
        assert (fade_in[0] == mean).all()  # the fade starts where the entry ends
        assert (loop[0] == fade_out[0]).all()  # a loop ends where the next cycle starts
        # the ramps: at least MIN_RAMP_S (0.3 s = 12.5 rows -> 13), within the speed cap
        assert len(entry) == len(exit_) == 13
    assert row == tables.num_rows
    assert tables.rows[0].tolist() == [13, 25, 25, 25, 13]  # fast: 0.6049 s / 24 ms = 25.2
    assert tables.table_bytes == 816 * 18 * 2 + 816 * 2 + 18 * 7 + 30 * 4 + 16
    assert tables.shortfall() is None


def test_speed_and_step_options_and_bad_input(gaits):
    tables = steer_tables(gaits, Calibration(), speed=150, step_ms=40)
    pieces = set_pieces(gaits, speed_cap_rad_s(150))  # the ramps plan for the row speed
    mean = mean_pose(gaits["backward"])
    entry_s = ramp_duration(pieces["backward"].entry.a, mean, speed_cap_rad_s(150))
    assert tables.speed == 150 and tables.durations_s[1, 0] == pytest.approx(entry_s)
    times, targets = sample(pieces["backward"].loop, 0.040)
    assert (tables.piece("backward", "loop")[0] == to_ticks(targets, Calibration(), times)).all()
    stock = steer_tables(load_set(f"stock:{STOCK}"), Calibration())
    assert stock.rows.tolist() == [[13, 35, 35, 35, 13]] * 6  # a 0.830 s cycle: 34.6 rows -> 35
    # the stock loops ask up to 345 units: a cap of 344 lags, 345 keeps up
    for cap, lags in ((300, True), (344, True), (345, False)):
        stock = steer_tables(load_set(f"stock:{STOCK}"), Calibration(speed_cap=cap))
        shortfall = stock.shortfall()
        assert (shortfall is not None) == lags, (cap, shortfall)
        if lags:
            assert shortfall.startswith("forward: servo 12 (l_hip_pitch) needs moving speed 345")
    with pytest.raises(HardwareError, match=f"exceeds the speed cap {CAP}"):
        steer_tables(gaits, Calibration(), speed=CAP + 1)
    with pytest.raises(HardwareError, match="at least 1 ms"):
        steer_tables(gaits, Calibration(), step_ms=0.5)
    with pytest.raises(HardwareError, match="at most 8192: raise `step_ms`"):
        steer_tables(gaits, Calibration(), step_ms=2)
    lower = list(Calibration().lower)
    lower[12] = 500  # servo 13 (r_knee) may not bend below 500
    with pytest.raises(LimitError, match=r"^forward entry: servo 13 \(r_knee\) leaves its limits"):
        steer_tables(gaits, Calibration(lower=tuple(lower)))


@needs_cc
@pytest.mark.parametrize("repeat_ms", [0, 40], ids=["on-change", "repeating"])
def test_the_program_plays_the_pieces_the_buttons_ask_for(tmp_path, tables, exe, repeat_ms):
    """None, U for 3 loops (U+1 on the way: other buttons are ignored), L for 2, D+L for
    1, release: the bus sees the ramp to the ready pose, then exactly those pieces, then
    the ready pose; every switch at a cycle's end."""
    fwd = RAMP_MS + 200  # the walk begins at the first poll (every 24 ms) after this
    tl = fwd + ms(tables, "forward", *PIECES) + 2 * ms(tables, "forward", "loop")
    sl = tl + ms(tables, "turn-left", *PIECES) + ms(tables, "turn-left", "loop")
    end = sl + ms(tables, "side-left", *PIECES)
    half = {role: ms(tables, role, "loop") // 2 for role in ROLES}
    at = {
        fwd: U,
        fwd + ms(tables, "forward", "entry", "fade_in") + half["forward"]: U | 16,
        tl - ms(tables, "forward", "fade_out", "exit") - half["forward"]: L,
        sl - ms(tables, "turn-left", "fade_out", "exit") - half["turn-left"]: D | L,
        end - ms(tables, "side-left", "fade_out", "exit") - half["side-left"]: 0,
    }
    script = ",".join(f"{t}:{v}" for t, v in sorted(at.items()))
    rc, calls = run_program(
        exe, tmp_path, RC100_SCRIPT=f"0:0,{script}", RC100_REPEAT_MS=str(repeat_ms),
        RC100_STOP_MS=str(end + 1000),
    )  # fmt: skip
    assert rc == 0 and calls[-1] == ["halt", "0"]
    syncs = sync_writes(calls)
    check_safe(syncs, Calibration())
    ramp, rows = syncs[0], np.stack(syncs[1:])
    assert (ramp[:, 1] == READY_POSE_TICKS).all()
    assert (ramp[:, 2] == ramp_speeds(np.full(18, 512), np.asarray(READY_POSE_TICKS), 60)).all()
    goals, waits = played(tables, [("forward", 3), ("turn-left", 2), ("side-left", 1)])
    assert rows.shape == (len(goals) + 1, 18, 3)
    assert (rows[:-1, :, 1] == goals).all() and (rows[:, :, 2] == CAP).all()
    assert (rows[-1, :, 1] == READY_POSE_TICKS).all()  # released: ends in the ready pose
    after = waits_after_syncs(calls)
    assert after[0] == RAMP_MS and after[1:-1] == waits.tolist() and after[-1] == 24
    said = [c[1] for c in calls if c[0] == "print" and len(c) == 2 and c[1]]
    assert said == ["forward", "turn-left", "side-left", "ready"]
    # START stops it holding the ready pose: torque off, broadcast then servo by servo
    assert torque_off(calls) == TORQUE_OFF and ["print", "stopped", "by", "START"] in calls


@needs_cc
def test_start_bus_errors_missing_servos_and_the_remote_stop_it_with_torque_off(
    tmp_path, tables, exe
):
    walk = RAMP_MS + 100
    goals, _ = played(tables, [("forward", 5)])
    # START in the forward loop: at once, torque off, after a prefix of the pieces
    stop = walk + ms(tables, "forward", "entry", "fade_in") + 500
    rc, calls = run_program(exe, tmp_path, RC100_SCRIPT=f"{walk}:1", RC100_STOP_MS=str(stop))
    rows = np.stack(sync_writes(calls)[1:])
    assert rc == 0 and torque_off(calls) == TORQUE_OFF and calls[-1] == ["halt", "0"]
    assert 0 < len(rows) < len(goals) and (rows[:, :, 1] == goals[: len(rows)]).all()
    assert ["print", "stopped", "by", "START"] in calls
    # the bus fails in the fade in: the sync write that sees it is the last
    fail = walk + ms(tables, "forward", "entry") + 300
    rc, calls = run_program(exe, tmp_path, RC100_SCRIPT=f"{walk}:1", RC100_BUS_FAIL_MS=str(fail))
    rows = np.stack(sync_writes(calls)[1:])
    assert rc == 5 and torque_off(calls) == TORQUE_OFF and calls[-1] == ["halt", "5"]
    assert (rows[:, :, 1] == goals[: len(rows)]).all()
    assert calls[calls.index(["write_byte", "254", "24", "0"]) - 1][0] == "sync"
    # a servo missing: nothing moves
    rc, calls = run_program(exe, tmp_path, DXL_MISSING="7")
    assert rc == 2 and ["print", "7"] in calls and not sync_writes(calls)
    assert torque_off(calls) == TORQUE_OFF
    # no wireless module: stops before it pings
    rc, calls = run_program(exe, tmp_path, RC100_INIT_FAIL="1")
    assert rc == 6 and not [c for c in calls if c[0] in ("ping", "sync")]
    assert torque_off(calls) == TORQUE_OFF


@needs_cc
def test_remote_timeout_option_releases_a_silent_remote(tmp_path, folder, tables):
    exe = build_steer(folder, tmp_path / "steer_timeout", "-DSTEER_RX_TIMEOUT_MS=300")
    walk = RAMP_MS + 100
    stop = walk + 4 * ms(tables, "forward", *PIECES)
    # U pressed once and never heard again: released 300 ms later, inside the fade in
    rc, calls = run_program(exe, tmp_path, RC100_SCRIPT=f"{walk}:1", RC100_STOP_MS=str(stop))
    goals, _ = played(tables, [("forward", 0)])
    rows = np.stack(sync_writes(calls)[1:])
    assert rc == 0 and (rows[:-1, :, 1] == goals).all()
    assert (rows[-1, :, 1] == READY_POSE_TICKS).all()
    # repeated every 100 ms it stays held until START
    rc, calls = run_program(
        exe, tmp_path, RC100_SCRIPT=f"{walk}:1", RC100_REPEAT_MS="100", RC100_STOP_MS=str(stop)
    )
    rows = np.stack(sync_writes(calls)[1:])
    goals, _ = played(tables, [("forward", 20)])
    assert rc == 0 and len(rows) > ms(tables, "forward", *PIECES) * 3 // 24
    assert (rows[:, :, 1] == goals[: len(rows)]).all()


def test_button_map_and_project_files(tmp_path, folder, tables):
    table = button_table()
    assert [ROLES[table[b]] for b in (U, D, L, R, D | L, D | R)] == list(ROLES)
    assert [b for b in range(16) if table[b] == NO_ROLE] == [0, 3, 7, 11, 12, 13, 14, 15]
    assert set(BUTTON_ROLES.values()) == set(ROLES)
    header = (folder / "steer_table.h").read_text()
    assert "STEER_BUTTON_ROLE[16] = {255, 0, 1, 255, 2, 2, 4, 255, 3, 3, 5, 255, 255," in header
    assert "#define STEER_NUM_ROWS 816" in header and f"#define STEER_SPEED {CAP}" in header
    assert sorted(p.name for p in folder.iterdir()) == sorted(PROJECT_FILES)
    for name in SHARED_FILES:  # the gait project's board files, byte for byte
        assert (folder / name).read_bytes() == (Path(str(source_folder())) / name).read_bytes()
    # the steering folder: each of its files once, as source or template, one syntax
    names = sorted(p.name for p in STEER.iterdir())
    assert names == sorted(
        n + TEMPLATE_SUFFIX if (STEER / (n + TEMPLATE_SUFFIX)).is_file() else n for n in STEER_FILES
    )
    used = set()
    for path in STEER.iterdir():
        text = path.read_text(encoding="utf-8")
        if path.name.endswith(TEMPLATE_SUFFIX):
            assert Template(text).is_valid(), path.name
            used |= set(Template(text).get_identifiers())
        else:
            exported = balance_lines(text, False)  # the Makefile's balance line: balance off
            assert "${" not in text and (folder / path.name).read_text() == exported, path.name
    assert used == set(template_fields(tables))
    readme = (folder / "README.md").read_text()
    assert "| D+L | side-left |" in readme and "`evogait_steer.bin`" in readme
    assert "31270 bytes" in readme
    with pytest.raises(OutputExistsError):
        write_cm530_set_project(
            builtin_set(), Calibration(), folder, speed=None, step_ms=None, force=False
        )


@needs_cc
def test_the_package_template_compiles_as_it_stands(tmp_path, folder):
    for source in (STEER / "steer_main.c.in", STEER / "zgb_hal_cm530.c", HERE / "zigbee_min.c"):
        done = subprocess.run(
            [HOST_CC, *HOST_FLAGS, "-fsyntax-only", f"-I{STEER}", f"-I{source_folder()}",
             f"-I{folder}", "-x", "c", str(source)], capture_output=True, text=True,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr


@pytest.mark.skipif(
    ARM_CC is None or shutil.which("make") is None,
    reason="arm-none-eabi-gcc (Debian package gcc-arm-none-eabi) or make is not installed",
)
def test_the_steering_program_builds_for_the_cortex_m3(tmp_path, gaits):
    folder, _ = write_cm530_set_project(
        gaits, Calibration(), tmp_path / "fw", speed=None, step_ms=None, force=False
    )
    need = subprocess.run(["make", "-C", str(folder)], capture_output=True, text=True)
    assert need.returncode != 0 and "DXL_DIR" in need.stdout
    need = subprocess.run(
        ["make", "-C", str(folder), f"DXL_SRC={HERE / 'dxl_noop.c'}"], capture_output=True,
        text=True,
    )  # fmt: skip
    assert need.returncode != 0 and "ZGB_DIR" in need.stdout
    # stand-ins for the Robotis dynamixel.c/dxl_hal.c and zigbee.c
    build = subprocess.run(
        ["make", "-C", str(folder), f"DXL_SRC={HERE / 'dxl_noop.c'}",
         f"ZGB_SRC={HERE / 'zigbee_min.c'}", "EXTRA_CFLAGS=-Werror -Wextra"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert build.returncode == 0, build.stdout + build.stderr
    text, data, bss = (int(v) for v in re.findall(r"\n\s*(\d+)\s+(\d+)\s+(\d+)", build.stdout)[0])
    print(f"evogait_steer.elf: text {text} data {data} bss {bss} bytes")
    assert 31270 < text < 48 * 1024 and data + bss < 4096  # the tables are most of it
    binary = (folder / "evogait_steer.bin").read_bytes()
    assert len(binary) == text + data
    words = np.frombuffer(binary[: 4 * 76], dtype="<u4")
    assert words[0] == 0x20010000 and 0x08003000 < words[1] < 0x08080000 and words[1] & 1
    symbols = subprocess.run(
        ["arm-none-eabi-nm", str(folder / "evogait_steer.elf")], capture_output=True, text=True
    ).stdout
    fields = [line.split() for line in symbols.splitlines()]
    address = {f[2]: int(f[0], 16) for f in fields if len(f) == 3}
    assert words[16 + 53] == address["UART5_IRQHandler"] | 1  # the wireless port's interrupt
    assert words[16 + 37] == address["USART1_IRQHandler"] | 1  # the Dynamixel bus'
