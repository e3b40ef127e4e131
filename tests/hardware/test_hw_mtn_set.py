"""``export --format mtn-set``: a steering set in the walking blocks of the stock Type A
motion file (tests/data/stock_typea/typea_blocks.mtn, cut from the real file): pages
kept byte for byte, the stock links, loops that import back to the set's gaits, format
variants kept, start -> loop -> end chains that walk in MuJoCo, bad inputs refused."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from evogait.cli import main
from evogait.gait import MatrixGait, load_gait_file
from evogait.motionfile.dropin import (
    PARTS,
    follow_links,
    motion_set,
    split_pages,
    stock_links,
)
from evogait.motionfile.read import read_motion
from evogait.motionfile.to_gait import sample_keyframes
from evogait.steer import ROLES, STOCK_BLOCKS, builtin_set
from evogait.transfer.calibration import (
    DEFAULT_SPEED_CAP,
    Calibration,
    load_calibration,
    save_calibration,
)
from evogait.units import rad_to_ticks

DATA = Path(__file__).resolve().parents[1] / "data" / "stock_typea"
BASE = DATA / "typea_blocks.mtn"
WRITTEN = range(32, 104)
# The stock forward block (module docstring of motionfile.dropin), read off the stock file by hand.
FORWARD_LINKS = {
    32: (33, 33), 33: (38, 42), 34: (35, 35), 35: (36, 40), 36: (37, 37), 37: (38, 42),
    38: (39, 39), 39: (36, 40), 40: (41, 41), 41: (0, 0), 42: (43, 43), 43: (0, 0),
}  # fmt: skip
TICK_TOL = 0.5 + 1e-6
"""A written goal is the target rounded to the nearest tick; the importer maps it back
exactly (robot ticks -> rad -> simulator ticks), so a keyframe is within half a tick."""


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> Path:
    """NEW.mtn: the built-in set written into the fixture, through the real CLI."""
    out = tmp_path_factory.mktemp("set") / "new.mtn"
    assert main(["export", "--format", "mtn-set", "--base", str(BASE), "--out", str(out)]) == 0
    return out


def _spans(data: bytes) -> dict[int, bytes]:
    return {n: data[a:b] for n, (a, b, _) in enumerate(split_pages(data), start=1)}


def _outside(data: bytes) -> bytes:
    """The bytes of a file but the pages 32-103 (header, other pages, gaps, trailer)."""
    spans = split_pages(data)
    parts, pos = [], 0
    for n, (a, b, _) in enumerate(spans, start=1):
        if n in WRITTEN:
            parts.append(data[pos:a])
            pos = b
    return b"|".join([*parts, data[pos:]])


def test_stock_links_are_the_stock_files_page_by_page():
    base = read_motion(BASE)
    assert stock_links("forward") == FORWARD_LINKS
    for role in ROLES:
        for page, links in stock_links(role).items():
            entry = base.pages[page - 1]
            assert links == (entry.next_page, entry.exit_page), (role, page)
            assert (entry.repeat, entry.inertial_force) == (1, 5)
    # turn left stops only through its E_R pair (66-67), turn right through E_L (76-77)
    assert stock_links("turn-left")[63] == (60, 60) and stock_links("turn-right")[73] == (74, 74)


def test_pages_not_replaced_are_byte_identical(written):
    base, new = BASE.read_bytes(), written.read_bytes()
    old_pages, new_pages = _spans(base), _spans(new)
    assert len(new_pages) == len(old_pages) == 114
    kept = [n for n in old_pages if n not in WRITTEN]
    assert kept == [*range(1, 32), *range(104, 115)]
    for n in kept:
        assert new_pages[n] == old_pages[n], n
    assert _outside(new) == _outside(base)  # header, BOM, gaps and '=#' too
    assert all(new_pages[n] != old_pages[n] for n in WRITTEN)
    # names of the written pages are the base's own
    old, now = read_motion(BASE), read_motion(written)
    assert [p.name for p in now.pages] == [p.name for p in old.pages]


def test_written_blocks_keep_the_stock_links_and_chain(written):
    base, new = read_motion(BASE), read_motion(written)
    cal = load_calibration(None)
    slots = list(cal.spec.servo_ids)
    ready = base.pages[30].poses[0][slots]
    for n in WRITTEN:
        old, page = base.pages[n - 1], new.pages[n - 1]
        assert (page.next_page, page.exit_page, page.repeat) == (
            old.next_page, old.exit_page, old.repeat
        )  # fmt: skip
        assert len(page.poses) == 7 and np.all(page.times_s == 0.08) and np.all(page.pauses_s == 0)
    for role in ROLES:
        first = STOCK_BLOCKS[role].first
        for k, part in enumerate(PARTS):
            even, odd = new.pages[first + 2 * k - 1], new.pages[first + 2 * k]
            assert even.speed_rate == odd.speed_rate, (role, part)
        for end in (first + 9, first + 11):  # E_L and E_R end exactly in page 31's pose
            assert np.array_equal(new.pages[end - 1].poses[-1][slots], ready)
    # every move, into each page from each page linking to it and from page 31 into the
    # start pages, within the default speed cap (units of 0.111 rpm; hand-computed)
    into = {n: {31} if (n - 32) % 12 in (0, 2) else set() for n in WRITTEN}
    for n in WRITTEN:
        for target in (new.pages[n - 1].next_page, new.pages[n - 1].exit_page):
            if target:
                into[target].add(n)
    worst, unit = 0.0, 0.111 * 6 * 1023 / 300  # ticks/s per speed unit (0.111 rpm, 300/1023 deg)
    for n in WRITTEN:
        page = new.pages[n - 1]
        step = 0.08 / page.speed_rate
        for source in into[n]:
            rows = np.vstack([new.pages[source - 1].poses[-1:], page.poses])[:, slots]
            worst = max(worst, np.abs(np.diff(rows, axis=0)).max() / step / unit)
    assert 100 < worst <= DEFAULT_SPEED_CAP, worst


@pytest.mark.parametrize("role", ROLES)
def test_each_loop_imports_back_to_the_sets_gait(written, tmp_path, capsys, role):
    first, last = STOCK_BLOCKS[role].loop
    out = tmp_path / f"{role}.json"
    assert main(["import", str(written), "--pages", f"{first}-{last}", "--out", str(out)]) == 0
    capsys.readouterr()
    back, gait = load_gait_file(out), builtin_set()[role]
    cal = load_calibration(None)
    # 28 keyframes a cycle; the period within the speed rate's 3 decimals (< 5e-4 relative)
    assert back.num_timestamps == 28
    assert back.period_s == pytest.approx(gait.period_s, rel=5e-4)
    k = np.arange(28)
    got = cal.to_ticks(back.joint_targets(k * back.period_s / 28))
    want = cal.to_ticks(gait.joint_targets(k * gait.period_s / 28))
    assert np.abs(got - want).max() <= TICK_TOL
    assert set(back.motor_ids) <= set(gait.motor_ids)


@pytest.mark.parametrize("cap", [300, 341, 342])
def test_a_stock_set_writes_the_stock_loop_pages_back_byte_for_byte(tmp_path, capsys, cap):
    calibration = save_calibration(Calibration(speed_cap=cap), tmp_path / "cal.json")
    out = tmp_path / "stock.mtn"
    code = main(["export", "--format", "mtn-set", "--base", str(BASE), "--out", str(out),
                 "--set", f"stock:{BASE}", "--calibration", str(calibration)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    old, new = _spans(BASE.read_bytes()), _spans(out.read_bytes())
    for role in ROLES:
        first, last = STOCK_BLOCKS[role].loop
        for n in range(first, last + 1):
            assert new[n] == old[n], n  # keyframes, rate 2.7, compliance, links, name
    # their keyframes ask up to 342 units: a lower speed cap is said in one warning line
    if cap >= 342:
        assert err == ""
        return
    (line,) = err.strip().splitlines()
    assert line.startswith("evogait: warning: page 36: servo 14 (l_knee) needs moving speed 342")
    assert f"speed cap is {cap}" in line and "will lag" in line


VARIANTS = {
    "stock: BOM, LF, 1.01, '=#'": lambda b: b,
    "no BOM, CRLF": lambda b: b.removeprefix(b"\xef\xbb\xbf").replace(b"\n", b"\r\n"),
    "1.00, no '=#', stray bytes": lambda b: (
        b.replace(b"version=1.01", b"version=1.00").removesuffix(b"=#").rstrip()
        + b"\n\x1a\xff junk \x00"
    ),
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_base_files_format_variant_is_kept(written, tmp_path, capsys, variant):
    data = VARIANTS[variant](BASE.read_bytes())
    base, out = tmp_path / "base.mtn", tmp_path / "new.mtn"
    base.write_bytes(data)
    assert main(["export", "--format", "mtn-set", "--base", str(base), "--out", str(out)]) == 0
    capsys.readouterr()
    new = out.read_bytes()
    assert new.startswith(b"\xef\xbb\xbf") == data.startswith(b"\xef\xbb\xbf")
    assert new.splitlines()[1] == data.splitlines()[1]  # the version line
    assert _outside(new) == _outside(data)  # header, other pages, trailer
    if b"\r\n" in data:
        assert new.count(b"\n") == new.count(b"\r\n") == data.count(b"\r\n")
    else:
        assert b"\r" not in new and new.count(b"\n") == data.count(b"\n")
    # the written pages are those written into the clean base
    clean, other = read_motion(written), read_motion(out)
    for n in WRITTEN:
        assert np.array_equal(clean.pages[n - 1].poses, other.pages[n - 1].poses)


def _chain_gait(motion, pages: list[int], cal) -> MatrixGait:
    """What the motion engine plays for ``pages`` after page 31, with 0.5 s held in the
    ready pose before and after, as a gait on an 8 ms grid (linear between keyframes)."""
    spec = cal.spec
    ready = motion.pages[30]
    poses, moves, pauses = [ready.poses[-1:]], [np.array([0.5])], [np.array([0.5])]
    for n in pages:
        page = motion.pages[n - 1]
        poses.append(page.poses)
        moves.append(page.times_s / page.speed_rate)
        pauses.append(page.pauses_s / page.speed_rate)
    poses, moves, pauses = (np.concatenate(x) for x in (poses, moves, pauses))
    total = float(moves.sum() + pauses.sum())
    grid = np.arange(round(total / 0.008)) * total / round(total / 0.008)
    robot = sample_keyframes(poses, moves, pauses, grid)[:, list(spec.servo_ids)]
    table = rad_to_ticks(cal.to_rad(robot), robot=spec).T
    return MatrixGait(table=table, motor_ids=spec.servo_ids, units="ax12", period_s=total)


def test_start_loop_end_chains_walk_in_mujoco_without_falling(written):
    """Forward from page 32 (what the RC-100 program plays) and turn left from its S_R
    page 58, two loops each, then stopped: the pages the links give, played on the
    nominal 1.7 kg robot."""
    from evogait.metrics import displacement, fell, heading_change
    from evogait.robot import pose
    from evogait.robot.build import build_model
    from evogait.robot.params import RobotParams
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    motion, cal = read_motion(written), load_calibration(None)
    forward = follow_links(motion, 32, stop_after=8)
    assert forward == [32, 33, 38, 39, 36, 37, 38, 39, 40, 41]
    turn = follow_links(motion, 58, stop_after=10)
    assert turn == [58, 59, 60, 61, 62, 63, 60, 61, 62, 63, 60, 61, 66, 67]
    assert follow_links(read_motion(BASE), 58, stop_after=10) == turn  # the stock's own
    robot = RobotParams(mass_kg=1.7)
    z_fall, _ = pose.fall_limits(build_model(robot))
    gaits = [_chain_gait(motion, pages, cal) for pages in (forward, turn)]
    with Simulator(2) as sim:
        trajs = [sim.run([g], Scenario(robot=robot, duration_s=g.period_s))[0] for g in gaits]
    for traj in trajs:
        assert not traj.unstable and not fell(traj, z_fall)
    (dx, dy), turned = displacement(trajs[0], z_fall), heading_change(trajs[1], z_fall)
    assert dx > 0.05 and abs(dy) < dx, (dx, dy)
    assert turned > 45.0, turned  # degrees, to the left


def test_motion_set_is_deterministic_and_quick():
    gaits, cal = builtin_set(), load_calibration(None)
    start = time.process_time()
    a = motion_set(BASE, gaits, cal)
    assert time.process_time() - start < 5.0
    assert motion_set(BASE, gaits, cal).data == a.data and a.warnings == ()
    assert sorted(a.pages) == list(WRITTEN)


def _refused(capsys, tmp_path, args: list[str], needle: str) -> None:
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(args) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("evogait: error: ") and needle in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_bad_inputs_one_line_exit_2_nothing_written(tmp_path, capsys, gait_file):
    out = str(tmp_path / "new.mtn")
    short = tmp_path / "short.mtn"  # pages 1..101 of the fixture (its links resolve)
    data = BASE.read_bytes()
    a, _, _ = split_pages(data)[101]
    short.write_bytes(data[:a] + b"=#")
    base = tmp_path / "base.mtn"
    base.write_bytes(data)
    mtn_set = ["export", "--format", "mtn-set"]
    for args, needle in [
        ([*mtn_set, "--out", out], "needs --base MY.mtn"),
        ([*mtn_set, "--base", str(gait_file), "--out", out], "line 1"),
        ([*mtn_set, "--base", str(tmp_path), "--out", out], "--base"),
        ([*mtn_set, "--base", str(base), "--out", str(base), "--force"], "is an input"),
        ([*mtn_set, "--base", str(short), "--out", out], "has 101 pages; a stock Type A"),
        ([*mtn_set, "--base", str(base), "--out", out, "--set", "nope"], "no such steering set"),
        ([*mtn_set, "fast", "--base", str(base), "--out", out], "not both"),
        ([*mtn_set, "--base", str(base), "--out", out, "--clamp"], "--clamp"),
        ([*mtn_set, "--base", str(base), "--out", out, "--steps", "8"], "--steps"),
        (["export", "--format", "mtn", "--set", "builtin", "--out", out], "mtn-set"),
        (["export", "fast", "--format", "mtn", "--base", str(base), "--out", out], "--base"),
        (["export", "--format", "mtn", "--out", out], "give a GAIT"),
    ]:
        _refused(capsys, tmp_path, args, needle)
    assert base.read_bytes() == data


def test_an_existing_output_needs_force(tmp_path, capsys):
    out = tmp_path / "new.mtn"
    out.write_text("mine")
    args = ["export", "--format", "mtn-set", "--base", str(BASE), "--out", str(out)]
    _refused(capsys, tmp_path, args, "exists")
    assert out.read_text() == "mine"
    assert main([*args, "--force"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"wrote {out}: 72 walking pages of set builtin: forward 32-43")
    assert line.endswith("42 other pages kept byte for byte")


def test_a_set_toml_maps_roles_to_gaits(tmp_path, capsys):
    toml = tmp_path / "set.toml"
    toml.write_text('[gaits]\nforward = "backward"\nbackward = "fast"\n')
    out = tmp_path / "new.mtn"
    args = ["export", "--format", "mtn-set", "--base", str(BASE), "--out", str(out)]
    assert main([*args, "--set", str(toml)]) == 0
    capsys.readouterr()
    gaits = builtin_set()
    plays = {"forward": "backward", "backward": "forward", "turn-left": "turn-left"}
    for role, gait in plays.items():  # role -> the built-in set's role whose gait it plays
        first, last = STOCK_BLOCKS[role].loop
        back = tmp_path / f"{role}.json"
        assert main(["import", str(out), "--pages", f"{first}-{last}", "--out", str(back)]) == 0
        doc = json.loads(back.read_text())
        assert doc["meta"]["pages"] == f"{first}-{last}"
        assert load_gait_file(back).period_s == pytest.approx(gaits[gait].period_s, rel=5e-4)
    capsys.readouterr()


def test_cm530_set_goes_to_the_set_project_writer(tmp_path, capsys):
    pytest.importorskip("evogait.cm530.steer_program")
    folder = tmp_path / "fw"
    code = main(["export", "--format", "cm530-c", "--set", "builtin", "--out", str(folder)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert captured.out.startswith(f"wrote {folder}: ")
