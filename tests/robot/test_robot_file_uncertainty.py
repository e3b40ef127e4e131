"""Robot files' ``[uncertainty]``: one sd per identified [servo] value, checked, kept."""

from __future__ import annotations

import tomllib

import pytest

from evogait.robot.file import RobotFileError, dumps_robot_file, parse_robot_file

BASE = {
    "robot": "bioloid-a",
    "servo": {"joint_latencies_s": [[13, 0.03], [14, 0.02]], "stiffness_scale": 0.9},
}


def test_written_and_read_back_the_same():
    rf = parse_robot_file(
        {**BASE, "uncertainty": {"joint_latencies_s": [[13, 0.001]], "stiffness_scale": 0.02}}
    )
    assert rf.uncertainty == {"joint_latencies_s": ((13, 0.001),), "stiffness_scale": 0.02}
    text = dumps_robot_file(rf)
    assert "[uncertainty]" in text
    assert parse_robot_file(tomllib.loads(text)) == rf
    # Without sds the file has no [uncertainty] table (older files read the same).
    assert "[uncertainty]" not in dumps_robot_file(parse_robot_file(BASE))


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"joint_latencies_s": [[15, 0.001]]}, "servo 15 has no \\[servo\\] value"),
        ({"punch": 1}, "the file sets no \\[servo\\] punch"),
        ({"joint_latencies_s": [[13, -1.0]]}, "must be finite and >= 0"),
        ({"joint_latencies_s": [[13, float("inf")]]}, "must be finite and >= 0"),
        ({"joint_latencies_s": [[13, 0.1], [13, 0.2]]}, "each ID once"),
        ({"nope": 1.0}, "unknown servo field"),
        ({"stiffness_scale": True}, "must be finite and >= 0"),
    ],
)
def test_bad_uncertainty_is_refused_in_one_line(table, message):
    with pytest.raises(RobotFileError, match=message) as info:
        parse_robot_file({**BASE, "uncertainty": table})
    assert "\n" not in str(info.value)
