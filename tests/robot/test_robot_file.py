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


# --- issue 20: what a robot file may hold, the same for every command -----------------
def _nested(depth: int) -> dict:
    """A made_by whose deepest table sits ``depth`` tables below [made_by]."""
    node: dict = {"v": 1}
    for _ in range(depth):
        node = {"a": node}
    return node


@pytest.mark.parametrize(
    "data, where",
    [
        ({"body": {"on_stand": True}}, "body: on_stand: not set by a robot file: the identif"),
        ({"body": {"on_stand": False}}, "body: on_stand: not set by a robot file"),
        (
            {"servo": {"joint_slopes": [[99, 32]]}},
            "servo: joint_slopes: servo ID 99 is outside 1..18",
        ),
        (
            {"servo": {"joint_slopes": [[19, 32]]}},
            "servo: joint_slopes: servo ID 19 is outside 1..18",
        ),
        ({"servo": {"joint_slopes": [[0, 32]]}}, "servo: joint_slopes: must be 1..253"),
        ({"servo": {"joint_slopes": [[1, 32], [1, 64]]}}, "joint_slopes names servo ID 1 twice"),
        ({"servo": {"joint_slopes": [[3, 16], [3, 16]]}}, "joint_slopes names servo ID 3 twice"),
        ({"servo": {"joint_slopes": [[1, 33]]}}, "compliance slope must be one of"),
        ({"made_by": _nested(17)}, "made_by: a.a.a.a.a.a.a.a.a.a.a.a.a.a.a.a.a: nested deeper"),
        ({"made_by": _nested(3000)}, "made_by: " + "a." * 16 + "a: nested deeper than 16"),
        ({"made_by": {"x": [[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]}}, "x[0]" + "[0]" * 15 + ": nested"),
        ({"made_by": {"x": math.nan}}, "made_by: x: must be finite, got nan"),
        ({"made_by": {"t": {"y": [1.0, -math.inf]}}}, "made_by: t.y[1]: must be finite, got -inf"),
        ({"made_by": {"x": 2**63}}, "made_by: x: integer 9223372036854775808 is outside 64 bits"),
        ({"made_by": {"x": 10**400}}, "made_by: x: integer <integer of 401 digits> is outside"),
        (
            {"made_by": {"x": "y" * 65_537}},
            "made_by: x: a string of 65537 characters; at most 65536",
        ),
        ({"made_by": {"x": None}}, "made_by: x: a NoneType is not a TOML value"),
        ({"made_by": {"x": b"1"}}, "made_by: x: a bytes is not a TOML value"),
        ({"made_by": {"x": {1: 2}}}, "made_by: x: key 1 is not a short string"),
        ({"made_by": {"x": ["y" * 60_000] * 17}}, "made_by: the file written back would be 1020"),
        ({"made_by": [1]}, "made_by: must be a table"),
    ],
)
def test_a_robot_file_is_bounded_at_load(data, where):
    with pytest.raises(RobotFileError) as err:
        parse_robot_file({"robot": "bioloid-a", **data}, "r.toml")
    msg = str(err.value)
    assert msg.startswith("r.toml: ") and where in msg and "\n" not in msg
    assert len(msg) < 400


def test_the_limits_themselves_are_accepted():
    deepest = {"robot": "bioloid-a", "made_by": {**_nested(16), "x": [[1] * 3] * 2}}
    assert parse_robot_file(deepest).made_by == deepest["made_by"]
    edge = {"i": [2**63 - 1, -(2**63)], "s": "y" * 65_536, "f": 1e308, "b": True}
    assert parse_robot_file({"robot": "bioloid-a", "made_by": edge}).made_by == edge
    slopes = [[i, 2 ** (1 + i % 7)] for i in range(1, 19)]  # every servo once
    rf = parse_robot_file({"robot": "bioloid-a-long", "servo": {"joint_slopes": slopes}})
    assert rf.params(1.0).servo.slope_of(18) == 2 ** (1 + 18 % 7)


def largest_robot_file() -> str:
    """The TOML of a robot file at every limit at once, written back just under 1 MB."""
    made_by = {"deep": _nested(15), "log": ["y" * 65_536] * 14, "pad": ["z" * 36_000] * 2}
    rf = parse_robot_file({"robot": "bioloid-a", "name": "n" * 200, "made_by": made_by})
    return dumps_robot_file(rf)


def test_the_largest_accepted_file_round_trips(tmp_path):
    text = largest_robot_file()
    assert 990_000 < len(text.encode()) <= 1_000_000
    path = tmp_path / "big.toml"
    path.write_text(text)
    rf = load_robot_file(path)
    again = save_robot_file(rf, tmp_path / "again.toml")
    assert again.read_text() == text and load_robot_file(again) == rf


def test_a_file_model_refuses_every_command_refuses(tmp_path):
    """One check at load: the parameters a run records (RobotModel) are refused alike."""
    for table, bad in [
        ("body", {"on_stand": True}),
        ("servo", {"joint_slopes": [[99, 32]]}),
        ("servo", {"joint_slopes": [[2, 32], [2, 32]]}),
    ]:
        with pytest.raises(ValueError, match="on_stand|joint_slopes"):
            RobotModel.model_validate({table: bad})
    # A RobotParams built by hand is held to the same servo IDs.
    with pytest.raises(ValueError, match="joint_slopes: servo ID 99 is outside 1..18"):
        RobotParams(servo=replace(SERVO_MODELS["measured"], joint_slopes=((99, 32),)))
    with pytest.raises(ValueError, match="names servo ID 4 twice"):
        replace(SERVO_MODELS["measured"], joint_slopes=((4, 32), (4, 64)))


def test_identify_still_puts_the_robot_on_its_stand():
    from evogait.identify.replay import segment_params

    class Seg:
        on_stand, slope = True, 16

    params = segment_params(Seg(), RobotParams())
    assert params.on_stand and params.servo.compliance_slope == 16
