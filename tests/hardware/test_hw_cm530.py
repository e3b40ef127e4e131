"""The generated CM-530 program: run on the host against a recording test double of the
Dynamixel API, and built for the Cortex-M3 with Debian's gcc-arm-none-eabi."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from click.testing import CliRunner
from cm530_build import ARM_CC, HERE, HOST_CC, build_host, run_program, sync_writes

from evogait.cli import cli
from evogait.cm530.gait_program import PROJECT_FILES, write_cm530_project
from evogait.outputs import OutputExistsError
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import RAMP_SETTLE_MS, make_plan, ramp_duration_ms, ramp_speeds


@pytest.fixture
def project(tmp_path, gait):
    plan = make_plan(gait, Calibration(), speed=200)
    return plan, write_cm530_project(plan, tmp_path / "cm530", gait_name="small")


@pytest.mark.skipif(HOST_CC is None, reason="no host C compiler (cc) to run the generated program")
def test_one_cycle_on_the_host_sends_exactly_the_gait_table(tmp_path, project):
    plan, folder = project
    exe = build_host(folder / "gait_main.c", [folder], tmp_path / "gait_host")
    present = np.arange(18) * 7 + 430
    rc, calls = run_program(exe, tmp_path, DXL_PRESENT=",".join(map(str, present)))
    assert rc == 0
    assert calls[1] == ["init", "0", "1"]  # device 0, baud number 1 = 1 Mbps
    assert [c[1] for c in calls if c[0] == "ping"] == [str(i) for i in range(1, 19)]
    assert not [c for c in calls if c[0] == "badsync"]
    syncs = sync_writes(calls)
    assert len(syncs) == 1 + plan.num_steps  # ramp + one cycle
    ramp, gait_rows = syncs[0], np.stack(syncs[1:])
    assert (ramp[:, 0] == np.arange(1, 19)).all()
    assert (ramp[:, 1] == plan.start_pose).all()
    assert (ramp[:, 2] == ramp_speeds(present, plan.start_pose, 60)).all()
    assert (gait_rows[:, :, 1] == plan.ticks).all()
    assert (gait_rows[:, :, 2] == 200).all()
    delays = [int(c[1]) for c in calls if c[0] == "delay"]
    assert delays[0] == ramp_duration_ms(present, plan.start_pose, 60) + RAMP_SETTLE_MS
    assert delays[1:] == plan.delays_ms.tolist()
    # stops safely: torque off by broadcast, then servo by servo
    torque = [c[1:] for c in calls if c[0] == "write_byte"]
    assert torque == [["254", "24", "0"]] + [[str(i), "24", "0"] for i in range(1, 19)]
    assert calls[-1] == ["halt", "0"]


@pytest.mark.skipif(HOST_CC is None, reason="no host C compiler (cc) to run the generated program")
def test_missing_servo_and_start_button_stop_the_program_safely(tmp_path, project):
    plan, folder = project
    exe = build_host(folder / "gait_main.c", [folder], tmp_path / "gait_host", cycles=0)
    rc, calls = run_program(exe, tmp_path, DXL_MISSING="7")
    assert rc == 2 and ["print", "7"] in calls and not sync_writes(calls)
    assert [c[1:] for c in calls if c[0] == "write_byte"][0] == ["254", "24", "0"]
    # cycles=0 runs until START: the 5th check of the button stops it
    rc, calls = run_program(exe, tmp_path, DXL_STOP_AFTER="5")
    assert rc == 0 and len(sync_writes(calls)) == 1 + 5
    assert [c[1:] for c in calls if c[0] == "write_byte"][-1] == ["18", "24", "0"]


def test_project_files_and_overwrite_protection(tmp_path, project):
    plan, folder = project
    assert sorted(p.name for p in folder.iterdir()) == sorted(PROJECT_FILES)
    table = (folder / "gait_table.h").read_text()
    assert "#define GAIT_NUM_STEPS 10" in table and "#define GAIT_SPEED 200" in table
    makefile = (folder / "Makefile").read_text()
    assert "-mcpu=cortex-m3 -mthumb" in makefile and "-Os" in makefile
    assert "ORIGIN = 0x08003000" in (folder / "cm530.ld").read_text()
    readme = (folder / "README.md").read_text()
    assert "Hold `#`" in readme and "Transmit File" in readme and "`GO`" in readme
    with pytest.raises(OutputExistsError):
        write_cm530_project(plan, folder)
    write_cm530_project(plan, folder, force=True)
    result = CliRunner().invoke(
        cli, ["export", "original", "--format", "cm530-c", "--out", str(folder)]
    )
    assert result.exit_code == 2 and "pass --force" in result.output


@pytest.mark.skipif(
    ARM_CC is None or shutil.which("make") is None,
    reason="arm-none-eabi-gcc (Debian package gcc-arm-none-eabi) or make is not installed",
)
def test_program_builds_for_the_cortex_m3(tmp_path, gait_file):
    folder = tmp_path / "fw"
    result = CliRunner().invoke(
        cli, ["export", str(gait_file), "--format", "cm530-c", "--out", str(folder)]
    )
    assert result.exit_code == 0, result.output
    # without the Robotis sources the Makefile says what it needs
    need = subprocess.run(["make", "-C", str(folder)], capture_output=True, text=True)
    assert need.returncode != 0 and "DXL_DIR" in need.stdout
    # with a do-nothing Dynamixel layer standing in for Robotis' dynamixel.c/dxl_hal.c
    build = subprocess.run(
        ["make", "-C", str(folder), f"DXL_SRC={HERE / 'dxl_noop.c'}",
         "EXTRA_CFLAGS=-Werror -Wextra"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert build.returncode == 0, build.stdout + build.stderr
    elf = folder / "evogait_gait.elf"
    header = subprocess.run(
        ["arm-none-eabi-readelf", "-h", "-S", str(elf)], capture_output=True, text=True
    ).stdout
    assert "ARM" in header
    assert any(".isr_vector" in line and "08003000" in line for line in header.splitlines())
    words = np.frombuffer((folder / "evogait_gait.bin").read_bytes()[:8], dtype="<u4")
    assert words[0] == 0x20010000  # initial stack: top of the 64 KB RAM
    assert 0x08003000 < words[1] < 0x08080000 and words[1] & 1  # Thumb reset handler
    assert (folder / "evogait_gait.hex").exists() and (folder / "evogait_gait.lss").exists()
