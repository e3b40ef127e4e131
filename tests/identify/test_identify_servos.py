"""``identify --per-servo``: hand-set per-servo and shared values recovered from
synthetic calibration recordings; uncertainties; one-line refusals; the robot file."""

from __future__ import annotations

import tomllib
from dataclasses import replace

import numpy as np
import pytest

from evogait.cli import main
from evogait.errors import InputError
from evogait.identify import synthetic
from evogait.identify.per_servo import (
    PER_SERVO,
    check_servo_recordings,
    identify_per_servo,
    nominal_values,
    with_servo_values,
)
from evogait.recording import Recording, save_recording
from evogait.robot.file import load_robot_file
from evogait.robot.params import RobotParams

# Two knees and a hip pitch (the nominal servo has 17.4 ms, kp x1, 1 tick, punch x1,
# zero 0), set apart by hand: one late, soft, with a wide dead band and an offset zero;
# one early and stiff; one in between. The robot's rotor inertia (x0.7) and strength
# (x0.87) are off the nominal too, as a robot's are: held at the nominal values, the
# same fit misses the knee's dead time by 3.5 ms and the hip's stiffness by 15 %.
HAND_SET = {
    13: {"latency_s": 0.041, "stiffness_scale": 0.75, "margin_ticks": 2.0,
         "punch_scale": 1.0, "zero_offset_ticks": 3.0},
    14: {"latency_s": 0.012, "stiffness_scale": 1.2, "margin_ticks": 1.0,
         "punch_scale": 1.0, "zero_offset_ticks": -2.0},
    11: {"latency_s": 0.025, "stiffness_scale": 0.9, "margin_ticks": 1.5,
         "punch_scale": 1.0, "zero_offset_ticks": 1.0},
}  # fmt: skip
SHARED_TRUTH = {"armature_kgm2": 0.0035, "stall_torque_nm": 1.3}
TRUTH = with_servo_values(
    replace(RobotParams(), servo=replace(RobotParams().servo, **SHARED_TRUTH)), HAND_SET
)
BUDGET = {"max_evals": 16, "lm_iterations": 4, "joint_iterations": 4, "num_threads": 2}


@pytest.fixture(scope="module")
def recordings():
    rng = np.random.default_rng(3)
    return [synthetic.servo_test_recording(rng, TRUTH, sid) for sid in HAND_SET]


@pytest.fixture(scope="module")
def fit(recordings):
    return identify_per_servo(recordings, seed=0, **BUDGET)


def test_with_servo_values_sets_exactly_the_tables():
    sv = TRUTH.servo
    assert sv.latency_of(13) == 0.041 and sv.latency_of(14) == 0.012
    assert sv.latency_of(15) == RobotParams().servo.latency_s  # untouched servos
    assert sv.margin_ticks_of(13) == 2.0 and sv.zero_offset_ticks_of(14) == -2.0
    assert nominal_values(TRUTH, 13) == HAND_SET[13]
    # kp scales with the strength: 0.75 x (1.3 / 1.5) of the nominal knee's.
    assert sv.kp_of(13) == pytest.approx(0.75 * 1.3 / 1.5 * RobotParams().servo.kp_of(13))


def test_the_recordings_are_the_servo_test(recordings):
    from evogait.servotest import servo_test

    test = servo_test()
    for rec, sid in zip(recordings, HAND_SET, strict=True):
        assert rec.sampled_ids == (sid,) and rec.kind == "step"
        assert np.array_equal(rec.goal_t_s, test.times_s)
        col = list(rec.servo_ids).index(sid)
        assert np.array_equal(rec.goal_ticks[:, col] - rec.goal_ticks[0, col], test.offsets)
        assert rec.settings["moving_speed"] == 400


def test_hand_set_values_are_recovered(fit):
    """Within the issue's bars: dead time 3 ms, stiffness 10 %, dead band half a tick."""
    for sid, want in HAND_SET.items():
        got = fit.params.servo
        assert abs(got.latency_of(sid) - want["latency_s"]) <= 0.003, sid
        ratio = got.kp_of(sid) / TRUTH.servo.kp_of(sid)
        assert abs(ratio - 1) <= 0.10, (sid, ratio)
        assert abs(got.margin_ticks_of(sid) - want["margin_ticks"]) <= 0.5, sid
        assert abs(got.zero_offset_ticks_of(sid) - want["zero_offset_ticks"]) <= 0.5, sid
    # The shared values, fitted with the servos' (measured: 0.00357 and 1.35).
    assert fit.params.servo.armature_kgm2 == pytest.approx(0.0035, rel=0.10)
    assert fit.params.servo.stall_torque_nm == pytest.approx(1.3, rel=0.10)
    # At the noise floor: +-1 tick uniform noise, then rounded (0.65 ticks RMS).
    assert fit.error_after < 0.70 < fit.error_before


def test_uncertainties_are_positive_finite_and_cover_the_dead_time(fit):
    for f in fit.servos.values():
        assert set(f.sd) == set(PER_SERVO)
        assert all(np.isfinite(v) and v > 0 for v in f.sd.values())
        # A dead time is resolved to the physics step at best: sd >= dt / sqrt(12).
        assert f.sd["latency_s"] >= 0.0025 / np.sqrt(12) - 1e-12
        assert f.not_shown == ()


def test_same_seed_same_fit_on_any_thread_count(recordings):
    small = {"max_evals": 6, "lm_iterations": 1, "joint_iterations": 1}
    one = identify_per_servo(recordings[:2], seed=0, num_threads=1, **small)
    two = identify_per_servo(recordings[:2], seed=0, num_threads=2, **small)
    assert one.params == two.params
    assert one.error_after == two.error_after
    assert {f.servo_id: f.sd for f in one.servos.values()} == {
        f.servo_id: f.sd for f in two.servos.values()
    }


def test_a_recording_without_motion_is_named(recordings):
    rec = recordings[0]
    still = Recording(**{**rec.__dict__, "position_ticks": np.full_like(rec.position_ticks, 240)})
    with pytest.raises(InputError, match=r"^servo 13: its recording shows no motion"):
        check_servo_recordings([still])
    high = Recording(
        **{**rec.__dict__, "position_ticks": np.clip(rec.position_ticks + 770, 0, 1023)}
    )
    with pytest.raises(InputError, match=r"^servo 13: its recording is saturated"):
        check_servo_recordings([high])
    with pytest.raises(InputError, match="servo 13 is recorded twice"):
        check_servo_recordings([rec, rec])


def test_cli_writes_a_robot_file_with_per_servo_tables(tmp_path, recordings, capsys):
    folder = tmp_path / "cal"
    folder.mkdir()
    for rec in recordings[:1]:  # one servo: the path, not the accuracy
        save_recording(rec, folder / f"servo_{rec.sampled_ids[0]:02d}.json")
    out = tmp_path / "mybot.toml"
    argv = ["identify", "--per-servo", str(folder), "--out", str(out), "--max-evals", "4"]
    argv += ["--iterations", "1"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "dead time ms" in text and "wrote" in text
    doc = tomllib.loads(out.read_text())
    assert {i for i, _ in doc["servo"]["joint_latencies_s"]} == {13}
    assert {i for i, _ in doc["uncertainty"]["joint_latencies_s"]} == {13}
    assert set(doc["servo"]) >= {"stall_torque_nm", "armature_kgm2"}  # the shared values
    assert doc["made_by"]["servos"]["13"]["error_after_ticks"] > 0
    assert doc["made_by"]["command"].endswith("--max-evals 4 --iterations 1")
    params = load_robot_file(out).params(1.7)
    assert params.servo.latency_of(13) == dict(doc["servo"]["joint_latencies_s"])[13]
    # Refused in one line, nothing written: an empty folder, an existing --out.
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["identify", "--per-servo", str(empty), "--out", str(tmp_path / "x.toml")]) == 2
    assert "no servo_*.json recordings" in capsys.readouterr().err
    assert main(argv) == 2
    assert not (tmp_path / "x.toml").exists()
    rec = str(folder / "servo_13.json")  # a budget the whole-robot fit does not have
    assert main(["identify", rec, "--out", str(tmp_path / "x.toml"), "--iterations", "2"]) == 2
    assert "`--iterations` is for `--per-servo` fits only" in capsys.readouterr().err
    assert not (tmp_path / "x.toml").exists()
