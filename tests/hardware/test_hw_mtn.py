"""RoboPlus Motion (.mtn) export/import: format, a hand-written file, round trips."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from evogait.cli import cli
from evogait.gait import MatrixGait, load_gait
from evogait.motionfile.errors import MotionFileError
from evogait.motionfile.read import parse_motion
from evogait.motionfile.to_gait import motion_to_gait
from evogait.motionfile.write import motion_export
from evogait.robot.bioloid_a.constants import GAIT_IDS, READY_POSE_TICKS, SERVO_IDS
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import LimitError
from evogait.units import rad_to_ticks

ENABLE = "enable=0 " + "1 " * 18 + "0 0 0 0 0 0 0"
COMPLIANCE = "compliance=" + "5 " * 26


def _step(id13: int, pause: str, time: str) -> str:
    values = list(READY_POSE_TICKS)
    values[12] = id13
    return "step=0 " + " ".join(map(str, values)) + " 0 0 0 0 0 0 0 " + f"{pause} {time}"


HAND_WRITTEN = "\n".join(
    [
        "\ufefftype=motion",
        "version=1.01",
        ENABLE,
        "motor_type=" + "0 " * 26,
        "page_begin",
        "name=Test A",
        COMPLIANCE,
        "play_param=2 0 1 2.0 32",
        _step(400, "0.000", "0.160"),
        _step(480, "0.080", "0.320"),
        "page_end",
        "page_begin",
        "name=Test B",
        COMPLIANCE,
        "play_param=0 0 2 1.0 32",
        _step(440, "0.000", "0.040"),
        "page_end",
        "=#",
        "",
    ]
)


def test_hand_written_motion_parses_to_exact_values():
    motion = parse_motion(HAND_WRITTEN)
    assert len(motion.pages) == 2 and motion.pages[0].name == "Test A"
    assert motion.pages[0].speed_rate == 2.0 and motion.pages[1].repeat == 2
    gait = motion_to_gait(motion, 1, 2, Calibration())
    # keyframes: 400 (move 0.08 s), 480 (move 0.16, pause 0.04), 440 (0.04), 440 (0.04)
    assert gait.period_s == pytest.approx(0.36) and gait.num_timestamps == 45
    assert gait.motor_ids == (13,) and gait.hold[1] == READY_POSE_TICKS[0]
    row = gait.table[0]
    expected = {
        0: 400,
        5: 420,
        10: 440,
        20: 480,
        23: 480,
        26: 472,
        30: 440,
        35: 440,
        40: 420,
        44: 404,
    }
    for k, value in expected.items():
        assert row[k] == pytest.approx(value, abs=1e-9), k
    smooth = motion_to_gait(motion, 1, 2, Calibration(), interpolation="smooth").table[0]
    assert smooth[5] == pytest.approx(400 + 80 * (0.5 - 0.5 * np.cos(np.pi / 4)))
    assert smooth[10] == pytest.approx(440)


def test_evenly_spaced_keyframes_import_as_they_are():
    text = HAND_WRITTEN.replace("0.080 0.320", "0.000 0.160").replace("2 1.0 32", "2 0.5 32")
    gait = motion_to_gait(parse_motion(text), 1, 2, Calibration())
    # every step now lasts 0.08 s: four keyframes, no resampling
    assert gait.num_timestamps == 4 and gait.period_s == pytest.approx(0.32)
    assert gait.table[0].tolist() == [400, 480, 440, 440]


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (HAND_WRITTEN.replace("page_end\n=#", ""), "file ends inside a page"),
        (HAND_WRITTEN.replace(" 0.000 0.040", " 0.040"), "line 16: step needs 28 numbers"),
        (
            HAND_WRITTEN.replace("play_param=2 0 1 2.0 32", "play_param=2 0 1 0 32"),
            "speed rate must be positive",
        ),
        (HAND_WRITTEN.replace("type=motion", "type=task"), "type is 'task'"),
    ],
)
def test_broken_motion_files_fail_with_one_line(text, needle):
    with pytest.raises(MotionFileError) as info:
        parse_motion(text, source="x.mtn")
    assert needle in str(info.value) and "\n" not in str(info.value)


def _ticks(gait, times):
    return rad_to_ticks(gait.joint_targets(times))


@pytest.mark.parametrize(("period_s", "num_timestamps"), [(1.0, 25), (1.0, 32), (0.83, 9)])
def test_round_trip_gait_mtn_gait_within_one_tick(period_s, num_timestamps):
    rng = np.random.default_rng(num_timestamps)
    base = np.asarray(READY_POSE_TICKS, dtype=float)[np.asarray(GAIT_IDS) - 1]
    table = base[:, None] + rng.uniform(-15, 15, size=(len(GAIT_IDS), num_timestamps))
    original = MatrixGait(table=table, motor_ids=GAIT_IDS, period_s=period_s, hold={1: 300.0})
    text = motion_export(original, Calibration()).text
    assert text.startswith("\ufefftype=motion\nversion=1.01\n") and text.endswith("=#\n")
    motion = parse_motion(text)
    num_pages = -(-num_timestamps // 7)
    assert len(motion.pages) == num_pages
    assert [p.next_page for p in motion.pages] == [*range(2, num_pages + 1), 1]  # a loop
    for page in motion.pages:
        assert len(page.poses) <= 7
        assert np.allclose(np.round(page.times_s / 0.008), page.times_s / 0.008)
    back = motion_to_gait(motion, 1, num_pages, Calibration())
    assert back.period_s == pytest.approx(period_s, rel=1e-3)
    times = np.arange(num_timestamps) * period_s / num_timestamps
    # compare at the original's timestamps, the copy's phases being the same
    got = rad_to_ticks(back.joint_targets(times * back.period_s / period_s))
    assert np.abs(got - _ticks(original, times)).max() <= 1.0


def test_exported_steps_carry_all_26_slots_and_robot_ticks():
    gait = load_gait("original")
    text = motion_export(gait, Calibration(), num_steps=14).text
    steps = [line for line in text.splitlines() if line.startswith("step=")]
    assert len(steps) == 14
    values = steps[0][5:].split()
    assert len(values) == 28 and values[0] == "0" and values[19:26] == ["0"] * 7
    expected = np.floor(rad_to_ticks(gait.joint_targets([0.0]))[0] + 0.5).astype(int)
    assert [int(v) for v in values[1:19]] == expected.tolist()


def test_export_refuses_a_gait_outside_the_limits():
    gait = MatrixGait(table=[[600.0, 500.0]], motor_ids=(13,), period_s=1.0)
    with pytest.raises(LimitError, match=r"servo 13 \(r_knee\) leaves its limits at t = 0.000 s"):
        motion_export(gait, Calibration())
    assert "step=" in motion_export(gait, Calibration(), clamp=True).text


def test_cli_export_and_import_round_trip(tmp_path, gait_file):
    runner = CliRunner()
    out = tmp_path / "walk.mtn"
    result = runner.invoke(cli, ["export", str(gait_file), "--format", "mtn", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes().startswith(b"\xef\xbb\xbf")
    again = runner.invoke(cli, ["export", str(gait_file), "--format", "mtn", "--out", str(out)])
    assert again.exit_code == 2 and "exists; pass --force" in again.output
    imported = tmp_path / "imported.json"
    result = runner.invoke(cli, ["import", str(out), "--pages", "1-2", "--out", str(imported)])
    assert result.exit_code == 0, result.output
    back = load_gait(imported)
    original = load_gait(gait_file)
    times = np.arange(10) * original.period_s / 10
    assert np.abs(_ticks(back, times) - _ticks(original, times)).max() <= 1.0
    bad = runner.invoke(
        cli, ["import", str(out), "--pages", "1-9", "--out", str(tmp_path / "x.json")]
    )
    assert bad.exit_code == 2 and "only 2 pages" in bad.output
    assert len(SERVO_IDS) == 18
