"""The hardware path takes the robot spec: bioloid-a-long, a legs-only robot, refusals."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from ax12_emulator import AX12Bus
from click.testing import CliRunner
from hw_helpers import small_gait

from evogait.cli import cli
from evogait.cm530.gait_program import cm530_project_files
from evogait.gait import MatrixGait, save_gait
from evogait.live.bus import Bus, read_pose
from evogait.live.play import play_gait
from evogait.motionfile.read import parse_motion
from evogait.motionfile.to_gait import motion_to_gait
from evogait.motionfile.write import motion_export
from evogait.robot import ROBOTS, get_robot
from evogait.transfer.calibration import (
    Calibration,
    calibration_from_dict,
    load_calibration,
    save_calibration,
)
from evogait.transfer.errors import CalibrationError, HardwareError, LimitError
from evogait.transfer.playback import make_plan

TYPE_A = get_robot("bioloid-a")
LONG = "bioloid-a-long"
LEGS_IDS = TYPE_A.servo_ids[6:]  # 7..18: hip yaw to ankle roll
LATENCY = ("--latency-ms", "100")
posix_only = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")


def on_robot(gait: MatrixGait, robot: str) -> MatrixGait:
    """The same table, motors and period on another robot."""
    return MatrixGait(
        table=gait.table,
        motor_ids=gait.motor_ids,
        units="ax12",
        period_s=gait.period_s,
        robot=robot,
    )


@pytest.fixture
def legs(monkeypatch):
    """A registered 12-servo robot (the Type A's legs, IDs 7..18) with its own joint names."""
    part = slice(6, 18)
    spec = TYPE_A.variant(
        name="test-legs",
        title="legs only",
        model_name="test_legs",
        servo_ids=LEGS_IDS,
        joint_names=tuple(f"leg_{name}" for name in TYPE_A.joint_names[part]),
        joint_axes=TYPE_A.joint_axes[part],
        zero_ticks=TYPE_A.zero_ticks[part],
        tick_limits=TYPE_A.tick_limits[part],
        ready_pose_ticks=TYPE_A.ready_pose_ticks[part],
    )
    monkeypatch.setitem(ROBOTS, spec.name, spec)
    return spec


# ---------------------------------------------------------------- bioloid-a-long
def test_long_calibration_has_the_type_a_defaults_and_its_own_name():
    cal = Calibration(robot=LONG)
    base = Calibration()
    assert (cal.sign, cal.offset, cal.lower, cal.upper) == (
        base.sign,
        base.offset,
        base.lower,
        base.upper,
    )
    assert cal.spec is get_robot(LONG) and cal != base
    document = cal.to_dict()
    assert document["robot"] == LONG
    assert document["servos"]["13"]["name"] == get_robot(LONG).joint_names[12]


def test_long_exports_equal_the_type_a_exports_of_the_same_ticks():
    gait = small_gait()
    long_gait = on_robot(gait, LONG)
    plan = make_plan(gait, Calibration(), speed=200)
    long_plan = make_plan(long_gait, Calibration(robot=LONG), speed=200)
    assert long_plan.robot is get_robot(LONG)
    assert np.array_equal(long_plan.ticks, plan.ticks)
    assert cm530_project_files(long_plan, "small") == cm530_project_files(plan, "small")
    long_text = motion_export(long_gait, Calibration(robot=LONG), name="small").text
    assert long_text == motion_export(gait, Calibration(), name="small").text
    back = motion_to_gait(parse_motion(long_text), 1, 2, Calibration(robot=LONG))
    assert back.robot == LONG and back.motor_ids == gait.motor_ids


def test_long_calibration_file_round_trip(tmp_path):
    path = save_calibration(Calibration(robot=LONG, speed_cap=250), tmp_path / "long.json")
    assert json.loads(path.read_text())["robot"] == LONG
    cal = load_calibration(path, get_robot(LONG))
    assert cal.robot == LONG and cal.speed_cap == 250
    assert load_calibration(None, get_robot(LONG)) == Calibration(robot=LONG)


# --------------------------------------------------------------------- refusals
def test_a_calibration_of_another_robot_is_refused_in_one_line(tmp_path):
    long_gait = on_robot(small_gait(), LONG)
    for produce in (make_plan, motion_export):
        with pytest.raises(CalibrationError) as error:
            produce(long_gait, Calibration())
        message = str(error.value)
        assert "\n" not in message
        assert "calibration of robot bioloid-a, not of bioloid-a-long (the gait's robot)" in message
    with pytest.raises(CalibrationError, match="not of bioloid-a "):
        make_plan(small_gait(), Calibration(robot=LONG))
    # A file that names no robot is a bioloid-a calibration.
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps({"format": "evogait-calibration", "speed_cap": 200}))
    assert load_calibration(plain).robot == "bioloid-a"
    with pytest.raises(CalibrationError, match=r"plain\.json is a calibration of robot bioloid-a"):
        load_calibration(plain, get_robot(LONG))


@pytest.mark.parametrize("name", ["bioloid-b", 7, ["bioloid-a"], "x" * 100])
def test_a_calibration_naming_an_unknown_robot_is_one_line(name):
    document = {"format": "evogait-calibration", "robot": name}
    with pytest.raises(CalibrationError) as error:
        calibration_from_dict(document, source="cal.json")
    message = str(error.value)
    assert message.startswith("cal.json: unknown robot") and "\n" not in message
    assert "choose one of: bioloid-a, bioloid-a-long" in message and len(message) < 140


def test_cli_export_refuses_a_calibration_of_another_robot(tmp_path):
    gait_file = save_gait(on_robot(small_gait(), LONG), tmp_path / "long.json")
    cal = save_calibration(Calibration(), tmp_path / "type_a.json")
    runner = CliRunner()
    refused = runner.invoke(
        cli,
        ["export", str(gait_file), "--format", "mtn", "--out", str(tmp_path / "a.mtn")]
        + ["--calibration", str(cal)],
    )
    assert refused.exit_code == 2 and len(refused.output.strip().splitlines()) == 1
    assert "not of bioloid-a-long (the gait's robot)" in refused.output
    assert not (tmp_path / "a.mtn").exists()
    for name, gait in (
        ("long", gait_file),
        ("type_a", save_gait(small_gait(), tmp_path / "a.json")),
    ):
        done = runner.invoke(
            cli, ["export", str(gait), "--format", "mtn", "--out", str(tmp_path / f"{name}.mtn")]
        )
        assert done.exit_code == 0, done.output
    # The same ticks give the same bytes (the page names are the file stems).
    long_text = (tmp_path / "long.mtn").read_text(encoding="utf-8").replace("name=long", "name=a")
    assert long_text == (tmp_path / "type_a.mtn").read_text(encoding="utf-8")


def test_cli_import_robot_names_the_gaits_robot(tmp_path):
    motion = tmp_path / "small.mtn"
    motion.write_text(motion_export(small_gait(), Calibration()).text, encoding="utf-8")
    out = tmp_path / "long.json"
    args = ["import", str(motion), "--pages", "1-2", "--out", str(out), "--robot", LONG]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["meta"]["robot"] == LONG
    cal = save_calibration(Calibration(), tmp_path / "type_a.json")
    refused = CliRunner().invoke(cli, [*args, "--force", "--calibration", str(cal)])
    assert refused.exit_code == 2 and "not of bioloid-a-long (--robot)" in refused.output


# ------------------------------------------------------------ a 12-servo robot
def test_legs_robot_defaults_plan_and_names_come_from_its_spec(legs):
    cal = Calibration(robot=legs.name)
    assert len(cal.offset) == 12 and cal.offset[:2] == (358.0, 666.0)
    assert (cal.lower[0], cal.upper[0]) == (0, 1023)  # its tick limits: not the Type A's
    assert cal.to_dict()["servos"]["13"]["name"] == "leg_r_knee"
    gait = on_robot(small_gait(), legs.name)
    plan = make_plan(gait, cal, speed=200)
    assert plan.ticks.shape == (plan.num_steps, 12)
    tight = Calibration(robot=legs.name, lower=(0,) * 6 + (300,) + (0,) * 5)  # ID 13
    with pytest.raises(LimitError, match=r"servo 13 \(leg_r_knee\) leaves its limits"):
        make_plan(gait, tight)


def test_legs_robot_cm530_and_mtn_exports(legs):
    gait = on_robot(small_gait(), legs.name)
    cal = Calibration(robot=legs.name)
    files = cm530_project_files(make_plan(gait, cal, speed=200), "legs")
    table = files["gait_table.h"]
    assert "#define GAIT_NUM_SERVOS 12" in table
    assert "GAIT_IDS[GAIT_NUM_SERVOS] = {7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};" in table
    assert "13 leg_r_knee" in table and "all 12 servos" in files["README.md"]
    text = motion_export(gait, cal).text
    assert "enable=" + " ".join(["0"] * 7 + ["1"] * 12 + ["0"] * 7) in text
    step = next(line for line in text.splitlines() if line.startswith("step="))
    goals = [int(v) for v in step[5:].split()[:26]]
    assert goals[:7] == [0] * 7 and goals[19:] == [0] * 7 and goals[7] == 358
    back = motion_to_gait(parse_motion(text, robot=legs), 1, 2, cal)
    assert back.robot == legs.name and back.motor_ids == gait.motor_ids
    assert np.allclose(back.table, gait.table, atol=0.5)


@posix_only
def test_legs_robot_on_the_bus_reads_and_plays_only_its_servos(tmp_path, legs):
    plan = make_plan(on_robot(small_gait(), legs.name), Calibration(robot=legs.name))
    with (
        AX12Bus(tmp_path, ids=list(LEGS_IDS)) as emu,
        Bus(str(emu.path), latency_ms=100, robot=legs) as bus,
    ):
        ticks, silent = read_pose(bus)
        report = play_gait(bus, plan, cycles=1)
    assert ticks.tolist() == [512] * 12 and silent == []
    assert report.cycles_done == 1 and report.torque_off
    assert {packet.servo_id for packet in emu.received} <= set(LEGS_IDS) | {0xFE}
    assert all(sorted(sync) == list(LEGS_IDS) for sync in emu.syncs())


@posix_only
def test_play_refuses_a_plan_of_another_robot_than_the_bus(tmp_path):
    plan = make_plan(on_robot(small_gait(), LONG), Calibration(robot=LONG))
    refused = pytest.raises(HardwareError, match="plan is for robot bioloid-a-long, the bus")
    with AX12Bus(tmp_path) as emu, Bus(str(emu.path), latency_ms=100) as bus, refused:
        play_gait(bus, plan)
    assert emu.received == []


# ---------------------------------------------------------------- pose --robot
@posix_only
def test_pose_robot_on_the_emulated_bus(tmp_path):
    present = {i: 500 + i for i in range(1, 19)}
    out = tmp_path / "long_cal.json"
    runner = CliRunner()
    with AX12Bus(tmp_path, positions=present) as emu:
        shown = runner.invoke(
            cli, ["pose", "--port", str(emu.path), "--json", "--robot", LONG, *LATENCY]
        )
        saved = runner.invoke(
            cli,
            ["pose", "--port", str(emu.path), "--robot", LONG, "--save-calibration", str(out)]
            + list(LATENCY),
        )
    assert shown.exit_code == 0, shown.output
    document = json.loads(shown.output)
    assert document["ticks"] == [present[i] for i in range(1, 19)]
    assert document["servos"]["13"]["name"] == get_robot(LONG).joint_names[12]
    assert saved.exit_code == 0, saved.output
    written = json.loads(out.read_text())
    assert written["robot"] == LONG and written["servos"]["13"]["offset"] == present[13]
    # That calibration is for bioloid-a-long: pose of the default robot refuses it
    # before a byte goes on the bus.
    with AX12Bus(tmp_path, positions=present) as emu:
        refused = runner.invoke(
            cli, ["pose", "--port", str(emu.path), "--calibration", str(out), *LATENCY]
        )
    assert refused.exit_code == 2 and len(refused.output.strip().splitlines()) == 1
    assert "is a calibration of robot bioloid-a-long, not of bioloid-a (--robot)" in refused.output
    assert emu.received == []
    bad = runner.invoke(cli, ["pose", "--port", "/dev/null", "--robot", "bioloid-b"])
    assert bad.exit_code == 2 and "bioloid-a-long" in bad.output
