"""The CM-530 program's own files in the package-data folder: one of each project file
(the gyro balance's included), one template syntax, and the files compile where they live
(host and Cortex-M3)."""

from __future__ import annotations

import subprocess
from pathlib import Path
from string import Template

import numpy as np
import pytest
from cm530_build import ARM_CC, HERE, HOST_CC, HOST_FLAGS, build_host, run_program, sync_writes

from evogait.balance import BalanceConfig
from evogait.cm530.gait_program import (
    BALANCE_FILES,
    PROJECT_FILES,
    TEMPLATE_SUFFIX,
    source_folder,
    template_fields,
    write_cm530_project,
)
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import make_plan

PACKAGE = Path(str(source_folder()))
TEMPLATES = sorted(PACKAGE.glob("*" + TEMPLATE_SUFFIX))
C_FILES = sorted(PACKAGE.glob("*.c")) + sorted(PACKAGE.glob("*.c" + TEMPLATE_SUFFIX))
BALANCE = BalanceConfig(enabled=True)


@pytest.fixture
def plan(gait):
    return make_plan(gait, Calibration(), speed=200)


@pytest.fixture
def generated(tmp_path, plan) -> Path:
    """A folder with only the generated headers (gait_table.h, balance_gains.h), for
    compiling the package files."""
    folder = write_cm530_project(plan, tmp_path / "export", gait_name="small", balance=BALANCE)
    only = tmp_path / "generated"
    only.mkdir()
    for name in ("gait_table.h", "balance_gains.h"):
        (only / name).write_bytes((folder / name).read_bytes())
    return only


def test_the_folder_holds_each_project_file_once_as_source_or_template():
    names = sorted(p.name for p in PACKAGE.iterdir())
    expected = sorted(
        name + TEMPLATE_SUFFIX if (PACKAGE / (name + TEMPLATE_SUFFIX)).is_file() else name
        for name in PROJECT_FILES + BALANCE_FILES
    )
    assert names == expected
    assert {p.name for p in TEMPLATES} == {
        "gait_main.c.in", "gait_table.h.in", "README.md.in", "balance_gains.h.in"
    }  # fmt: skip


def test_templates_use_one_syntax_and_exactly_the_fields(plan):
    fields = template_fields(plan, "small")
    used = set()
    for path in TEMPLATES:
        template = Template(path.read_text(encoding="utf-8"))
        assert template.is_valid(), path.name  # no "$" outside ${field}
        used |= set(template.get_identifiers())
    assert used == set(fields)
    for path in set(PACKAGE.iterdir()) - set(TEMPLATES):
        assert "${" not in path.read_text(encoding="utf-8"), path.name


def test_sources_are_exported_byte_for_byte(tmp_path, plan):
    folder = write_cm530_project(plan, tmp_path / "export", gait_name="small", balance=BALANCE)
    for path in set(PACKAGE.iterdir()) - set(TEMPLATES):
        assert (folder / path.name).read_bytes() == path.read_bytes(), path.name


@pytest.mark.skipif(HOST_CC is None, reason="no host C compiler (cc)")
@pytest.mark.parametrize("source", C_FILES, ids=lambda p: p.name)
def test_every_c_file_of_the_package_compiles_on_the_host(source, generated):
    done = subprocess.run(
        [HOST_CC, *HOST_FLAGS, "-fsyntax-only", f"-I{generated}", "-x", "c", str(source)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr


@pytest.mark.skipif(HOST_CC is None, reason="no host C compiler (cc)")
def test_the_package_template_runs_one_cycle_on_the_host_double(tmp_path, plan, generated):
    exe = build_host(
        PACKAGE / "gait_main.c.in", [PACKAGE, generated], tmp_path / "gait_host",
        extra=[PACKAGE / "balance.c", HERE / "adc_double.c"],
    )  # fmt: skip
    rc, calls = run_program(exe, tmp_path)
    assert rc == 0 and calls[-1] == ["halt", "0"]
    rows = np.stack(sync_writes(calls)[1:])
    assert (rows[:, :, 1] == plan.ticks).all() and (rows[:, :, 2] == 200).all()


@pytest.mark.skipif(ARM_CC is None, reason="arm-none-eabi-gcc (gcc-arm-none-eabi) is not installed")
def test_the_package_files_link_for_the_cortex_m3(tmp_path, generated):
    elf = tmp_path / "gait.elf"
    done = subprocess.run(
        [ARM_CC, "-mcpu=cortex-m3", "-mthumb", "-Os", "-std=gnu99", *HOST_FLAGS[1:],
         f"-I{generated}", f"-I{PACKAGE}", "-x", "c", str(PACKAGE / "gait_main.c.in"),
         "-x", "none", str(PACKAGE / "board_cm530.c"), str(PACKAGE / "startup_cm530.c"),
         str(PACKAGE / "balance.c"), str(PACKAGE / "gyro_cm530.c"), str(HERE / "dxl_noop.c"),
         "-T", str(PACKAGE / "cm530.ld"), "-nostartfiles",
         "-Wl,--gc-sections", "-o", str(elf)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    sections = subprocess.run(
        ["arm-none-eabi-readelf", "-S", str(elf)], capture_output=True, text=True
    ).stdout
    assert any(".isr_vector" in line and "08003000" in line for line in sections.splitlines())
