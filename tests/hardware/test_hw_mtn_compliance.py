"""Compliance levels of RoboPlus Motion pages <-> the gait's compliance slopes.

The file below is written the way RoboPlus writes the Type A walk (fact sheet section
7): the Walk Ready pose, 7 steps of 0.08 s per page, speed rate 2.1 on the start page
and 2.7 on the loop pages, compliance 7 on IDs 1-2, 6 on IDs 15-18 on the start page
and 5 elsewhere. No stock Robotis file ships with the repository, so its step tables
are small swings around Walk Ready rather than the real walk's.
"""

from __future__ import annotations

import json

import pytest

from evogait.cli import main
from evogait.gait import MatrixGait, load_gait_file
from evogait.motionfile.errors import MotionFileError
from evogait.motionfile.read import parse_motion
from evogait.motionfile.to_gait import motion_compliance, motion_to_gait
from evogait.motionfile.write import motion_export
from evogait.transfer.calibration import Calibration

# Fact sheet section 7, page 31 "Walk Ready", IDs 1..18.
WALK_READY = [235, 788, 279, 744, 462, 561, 358, 666, 507, 516, 341, 682, 240, 783, 647, 376]
WALK_READY += [507, 516]
ENABLE = "enable=0 " + "1 " * 18 + "0 " * 7


def _levels(ankles: int, shoulders: int = 7, rest: int = 5) -> list[int]:
    """26 levels, IDs 0..25: shoulders on 1-2, ankles on 15-18."""
    levels = [rest] * 26
    levels[1:3] = [shoulders] * 2
    levels[15:19] = [ankles] * 4
    return levels


def _page(name: str, levels: list[int], rate: str, nxt: int, swing: int) -> list[str]:
    steps = []
    for k in range(7):
        pose = list(WALK_READY)
        pose[0] += swing * (k % 2)  # ID 1: arm swing
        pose[12] += swing * ((k + 1) % 2)  # ID 13
        steps.append("step=0 " + " ".join(map(str, pose)) + " 0" * 7 + " 0.000 0.080")
    return [
        "page_begin",
        f"name={name}",
        "compliance=" + " ".join(map(str, levels)),
        f"play_param={nxt} 0 1 {rate} 5",
        *steps,
        "page_end",
    ]


def walk_text(start_ankles: int = 6, loop_ankles: int = 5) -> str:
    lines = ["\ufefftype=motion", "version=1.01", ENABLE, "motor_type=" + "0 " * 26]
    lines += _page("F_S_L", _levels(start_ankles), "2.1", 2, 8)
    lines += _page("F_M_L", _levels(loop_ankles), "2.7", 3, 10)
    lines += _page("F_M_R", _levels(loop_ankles), "2.7", 2, -10)
    return "\n".join([*lines, "=#", ""])


def by_hand(shoulders: int, ankles: int, rest: int = 32) -> dict[int, int]:
    slopes = dict.fromkeys(range(1, 19), rest)
    slopes.update({1: shoulders, 2: shoulders, 15: ankles, 16: ankles, 17: ankles, 18: ankles})
    return slopes


def test_start_page_levels_become_slopes_two_to_the_level():
    gait = motion_to_gait(parse_motion(walk_text()), 1, 1, Calibration())
    # level 7 -> 128 on the shoulders, 6 -> 64 on the ankles, 5 -> 32 elsewhere
    assert dict(gait.compliance) == by_hand(shoulders=128, ankles=64)
    assert {1, 13} <= set(gait.motor_ids) and 15 in gait.hold


def test_loop_pages_agree_without_a_warning():
    lines: list[str] = []
    gait = motion_to_gait(parse_motion(walk_text()), 2, 3, Calibration(), warn_fn=lines.append)
    assert dict(gait.compliance) == by_hand(shoulders=128, ankles=32)
    assert lines == []


def test_disagreeing_pages_take_the_level_held_longest_and_say_so_once():
    lines: list[str] = []
    gait = motion_to_gait(parse_motion(walk_text()), 1, 3, Calibration(), warn_fn=lines.append)
    # Start page 0.56 s / 2.1 against two loop pages of 0.56 s / 2.7 each: the loop wins.
    assert dict(gait.compliance) == by_hand(shoulders=128, ankles=32)
    assert lines == [
        "pages 1-3 disagree on the compliance of IDs 15, 16, 17, 18; each ID gets the level "
        "held longest in the loop: ID 15 level 5, ID 16 level 5, ID 17 level 5, ID 18 level 5"
    ]


def test_repeats_and_speed_rates_weigh_the_choice():
    text = walk_text().replace("play_param=2 0 1 2.1 5", "play_param=2 0 3 2.1 5")
    slopes, warning = motion_compliance(parse_motion(text), 1, 3, tuple(range(1, 19)))
    assert slopes[15] == 64 and "ID 15 level 6" in warning  # 3 x 0.267 s > 2 x 0.207 s


def test_a_tie_goes_to_the_earlier_page():
    text = walk_text(start_ankles=6, loop_ankles=4).replace(" 2.1 5", " 2.7 5")
    slopes, warning = motion_compliance(parse_motion(text), 1, 2, tuple(range(1, 19)))
    assert slopes[15] == 64 and warning is not None
    slopes, _ = motion_compliance(parse_motion(text), 2, 3, tuple(range(1, 19)))
    assert slopes[15] == 16


def test_the_cli_import_prints_one_warning_line_and_writes_the_slopes(tmp_path, capsys):
    source, out = tmp_path / "walk.mtn", tmp_path / "walk.json"
    source.write_text(walk_text(), encoding="utf-8")
    assert main(["import", str(source), "--pages", "1-3", "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("evogait: warning: pages 1-3 disagree")
    meta = json.loads(out.read_text())["meta"]
    assert meta["compliance"] == {str(k): v for k, v in by_hand(128, 32).items()}
    assert load_gait_file(out).compliance == by_hand(128, 32)


@pytest.mark.parametrize("level", [0, 8, -1, 25])
def test_a_level_outside_1_to_7_on_a_played_page_is_refused(level):
    text = walk_text().replace("compliance=5 7 7 5 5", f"compliance=5 7 7 5 {level}", 1)
    motion = parse_motion(text)  # parsing stays lenient
    with pytest.raises(MotionFileError, match=f"page 1: compliance level {level} of ID 4 is"):
        motion_to_gait(motion, 1, 3, Calibration())
    motion_to_gait(motion, 2, 3, Calibration())  # page 1 not played: fine


def test_disabled_slots_are_not_read():
    text = walk_text().replace(ENABLE, "enable=0 " + "1 " * 17 + "0 " * 8)  # ID 18 off
    levels = _levels(6)
    levels[0] = levels[18] = 0  # the dummy slot and the disabled ID
    old = "compliance=" + " ".join(map(str, _levels(6)))
    assert old in text
    text = text.replace(old, "compliance=" + " ".join(map(str, levels)))
    gait = motion_to_gait(parse_motion(text), 1, 1, Calibration())
    assert 18 not in gait.compliance and gait.compliance[17] == 64


def test_export_writes_log2_of_each_slope_and_5_without_one(gait):
    pages = parse_motion(motion_export(gait, Calibration()).text).pages
    assert gait.compliance is None and all(p.compliance == (5,) * 26 for p in pages)
    walk = MatrixGait(table=gait.table, motor_ids=gait.motor_ids, compliance=by_hand(128, 64))
    pages = parse_motion(motion_export(walk, Calibration(), first_page=2).text).pages
    assert pages[0].compliance == (5,) * 26  # the empty page before the gait
    assert all(p.compliance == tuple(_levels(6)) for p in pages[1:])


def test_import_export_import_round_trip():
    calibration = Calibration()
    first = motion_to_gait(parse_motion(walk_text()), 1, 1, calibration)
    text = motion_export(first, calibration).text
    motion = parse_motion(text)
    assert {p.compliance for p in motion.pages} == {tuple(_levels(6))}
    again = motion_to_gait(motion, 1, len(motion.pages), calibration)
    assert again.compliance == first.compliance == by_hand(128, 64)


def test_export_of_a_partial_mapping_reimports_with_the_default_elsewhere(gait):
    partial = MatrixGait(table=gait.table, motor_ids=gait.motor_ids, compliance={15: 2})
    motion = parse_motion(motion_export(partial, Calibration()).text)
    again = motion_to_gait(motion, 1, len(motion.pages), Calibration())
    assert again.compliance == {**dict.fromkeys(range(1, 19), 32), 15: 2}
