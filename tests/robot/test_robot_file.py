"""Robot files (robot/file.py): strict reading, the parameters they give, round trip."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import pytest

from evogait.robot.file import (
    Overrides,
    RobotFile,
    RobotFileError,
    RobotModel,
    dumps_robot_file,
    load_robot_file,
    parse_robot_file,
    save_robot_file,
)
from evogait.robot.params import SERVO_MODELS, RobotParams

TEXT = """\
robot = "bioloid-a"
name = "my-bioloid"
[servo]
stiffness_scale = 0.92
latency_s = 0.031
joint_slopes = [[3, 16]]
[body]
torso_com_offset_m = [0.004, -0.001, 0]
floor_friction = 0.7
[made_by]
tool = "evogait identify"
when = 2024-05-01T10:00:00
fit = { rms_rad = 0.01, recordings = ["a.json", "b \\"c\\".json"] }
[made_by."odd key"]
runs = [{ x = 1 }, { x = 2.5 }]
"""


@pytest.fixture
def path(tmp_path):
    p = tmp_path / "robot.toml"
    p.write_text(TEXT)
    return p


def test_a_robot_file_gives_its_robot_with_the_overrides(path):
    rf = load_robot_file(path)
    assert (rf.robot, rf.name) == ("bioloid-a", "my-bioloid")
    params = rf.params(0.58, sim_dt=0.002, moving_speed=300)
    base = SERVO_MODELS["measured"]
    assert params.servo == replace(
        base, stiffness_scale=0.92, latency_s=0.031, joint_slopes=((3, 16),), moving_speed=300
    )
    assert (params.mass_kg, params.sim_dt, params.name) == (0.58, 0.002, "bioloid-a")
    assert params.torso_com_offset_m == (0.004, -0.001, 0.0) and params.floor_friction == 0.7
    # The formula servo as the base: the file's fields over its own.
    formula = rf.params(0.58, servo_model="formula").servo
    assert formula == replace(SERVO_MODELS["formula"], **dict(rf.model.overrides.servo))
    # Provenance is kept as read.
    assert rf.made_by["fit"]["recordings"][1] == 'b "c".json'


def test_round_trip(path, tmp_path):
    rf = load_robot_file(path)
    out = save_robot_file(rf, tmp_path / "again.toml")
    assert load_robot_file(out) == rf
    assert tomllib.loads(dumps_robot_file(rf))["made_by"]["odd key"]["runs"][1]["x"] == 2.5
    bare = RobotFile(robot="bioloid-a-long")
    assert parse_robot_file(tomllib.loads(dumps_robot_file(bare))) == bare


def test_overrides_are_hashable_picklable_data():
    import pickle

    model = RobotModel(servo={"latency_s": 0.05}, body={"floor_tilt_rad": [0.01, 0.0]})
    o = model.overrides
    assert o == Overrides((("latency_s", 0.05),), (("floor_tilt_rad", (0.01, 0.0)),))
    assert pickle.loads(pickle.dumps(o)) == o and hash(o) == hash(model)
    assert RobotModel().overrides.apply(RobotParams()) == RobotParams()


@pytest.mark.parametrize(
    "data, where",
    [
        ({}, "robot: Field required"),
        ({"robot": "bioloid-b"}, "robot: unknown robot"),
        ({"robot": "bioloid-a", "colour": 1}, "colour: unknown key"),
        ({"robot": "bioloid-a", "servo": {"damping": 1.0}}, "servo: damping: unknown servo"),
        ({"robot": "bioloid-a", "servo": {"latency_s": "1"}}, "servo: latency_s:"),
        (
            {"robot": "bioloid-a", "servo": {"latency_s": math.nan}},
            "latency_s: Input should be a fin",
        ),
        ({"robot": "bioloid-a", "servo": {"latency_s": 0.9}}, "latency_s: must be 0..0.5"),
        ({"robot": "bioloid-a", "servo": {"stiffness_scale": 0.0}}, "must be 0.01..100"),
        ({"robot": "bioloid-a", "servo": {"moving_speed": 5}}, "moving_speed: unknown servo field"),
        ({"robot": "bioloid-a", "servo": {"compliance_slope": 5}}, "servo: compliance slope must"),
        ({"robot": "bioloid-a", "servo": {"quantise_goals": 1}}, "quantise_goals:"),
        ({"robot": "bioloid-a", "servo": {"punch": 1.5}}, "punch:"),
        ({"robot": "bioloid-a", "servo": 3}, "servo: must be a table"),
        ({"robot": "bioloid-a", "body": {"mass_kg": 1.0}}, "body: mass_kg: unknown body field"),
        ({"robot": "bioloid-a", "body": {"torso_com_offset_m": [0.0, 0.0]}}, "torso_com_offset_m"),
        ({"robot": "bioloid-a", "body": {"torso_com_offset_m": [0, 0, 1.0]}}, "must be -0.1..0.1"),
        ({"robot": "bioloid-a", "name": ""}, "name:"),
    ],
)
def test_every_bad_file_is_one_line_naming_the_key(data, where):
    with pytest.raises(RobotFileError) as err:
        parse_robot_file(data, "r.toml")
    msg = str(err.value)
    assert msg.startswith("r.toml: ") and where in msg and "\n" not in msg


def test_unreadable_files_are_one_line(tmp_path):
    for text, expect in [("robot = ", "not valid TOML"), ("x" * 1_000_001, "robot file")]:
        p = tmp_path / "bad.toml"
        p.write_text(text)
        with pytest.raises(RobotFileError, match=expect):
            load_robot_file(p)
    with pytest.raises(RobotFileError, match="no such file"):
        load_robot_file(tmp_path / "none.toml")
