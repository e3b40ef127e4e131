"""robustness() and `evogait robustness` with real MuJoCo (1-2 cycles, few trials)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from evogait.cli import main
from evogait.errors import InputError
from evogait.gait import original_gait
from evogait.robot.params import FORMULA_SERVO, preset
from evogait.robust import PARAMETERS, RandomiseConfig, robustness, wilson_interval
from evogait.robust.robustness import outcome


def test_zero_width_ranges_repeat_the_nominal_rollout(zero_ranges):
    gait, base = original_gait(), preset("vrep")
    r = robustness(gait, 3, base, zero_ranges, num_cycles=1, sensitivity_steps=0, num_workers=2)
    nominal = outcome(gait, base, 1)
    assert r["nominal"] == nominal and nominal["survived"]
    assert all({k: t[k] for k in nominal} == nominal for t in r["per_trial"])
    assert r["success_rate"] == 1.0 and r["success_ci95"] == list(wilson_interval(3, 3))
    assert r["dx_m"] == {"p10": nominal["dx_m"], "median": nominal["dx_m"], "p90": nominal["dx_m"]}
    assert nominal["speed_m_s"] == pytest.approx(nominal["dx_m"] / nominal["time_s"])
    assert r["sensitivity"] == {}


def test_a_gait_that_falls_nominally_survives_nowhere(zero_ranges):
    # The original gait falls in its second cycle on the 1.7 kg robot with the formula servo.
    base = replace(preset("physical"), servo=FORMULA_SERVO)
    sv = FORMULA_SERVO  # zero-width at its absolute values (scales stay 1)
    at_base = zero_ranges.model_copy(
        update={
            "supply_voltage_v": (sv.supply_voltage_v,) * 2,
            "latency_s": (sv.latency_s,) * 2,
        }
    )
    r = robustness(original_gait(), 4, base, at_base, num_cycles=2, sensitivity_steps=0)
    assert r["nominal"]["survived"] is False
    assert r["success_rate"] == 0.0 and r["success_ci95"] == [0.0, pytest.approx(0.4899, abs=1e-4)]
    assert r["speed_m_s"]["median"] == pytest.approx(r["dx_m"]["median"] / r["nominal"]["time_s"])


def test_results_do_not_depend_on_threads_and_the_sweep_is_one_at_a_time():
    gait, base = original_gait(), preset("vrep")
    ranges = RandomiseConfig(floor_friction=(0.6, 1.0), compliance_slope=(16, 32))
    a = robustness(gait, 3, base, ranges, seed=2, num_cycles=1, sensitivity_steps=2, num_workers=1)
    b = robustness(gait, 3, base, ranges, seed=2, num_cycles=1, sensitivity_steps=2, num_workers=3)
    assert a == b
    s = a["sensitivity"]
    assert s["floor_friction"]["values"] == [0.6, 1.0] and s["compliance_slope"]["values"] == [
        16,
        32,
    ]
    assert s["mass_scale"]["values"] == [0.9, 1.1] and s["mass_scale"]["nominal"] == 1.0
    for entry in s.values():
        assert len(entry["fell"]) == len(entry["values"]) == len(entry["dx_m"])
        assert {"falls_below", "falls_above"} <= set(entry)
    assert a["ranges"]["compliance_slope"] == [16, 32]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"trials": 0}, "`trials` must be 1..10000"),
        ({"seed": -1}, "`seed` must be a non-negative integer"),
        ({"num_cycles": 0}, "`num_cycles` must be a positive integer"),
        ({"num_cycles": 400}, "`num_cycles` 400 of 11.782 s is 4712.8 s of simulation; at most"),
        ({"sensitivity_steps": 51}, "`sensitivity_steps` must be 0..50"),
    ],
)
def test_bad_arguments_are_one_line(kwargs, message):
    args = {"trials": 1, **kwargs}
    with pytest.raises(InputError, match=message):
        robustness(original_gait(), args.pop("trials"), preset("vrep"), **args)


def test_cli_json_keys_and_progress(tmp_path, capsys):
    ranges = tmp_path / "r.toml"
    ranges.write_text("[randomise]\nmass_scale = [1.0, 1.0]\ncompliance_slope = [32]\n")
    argv = ["robustness", "original", "--trials", "2", "--cycles", "1", "--ranges", str(ranges)]
    assert main([*argv, "--sensitivity-steps", "1", "--json"]) == 0
    out = capsys.readouterr()
    r = json.loads(out.out)
    for key in ("trials", "success_rate", "success_ci95", "dx_m", "speed_m_s", "ranges"):
        assert key in r
    assert set(r["dx_m"]) == set(r["speed_m_s"]) == {"p10", "median", "p90"}
    assert "sensitivity" in r and r["ranges"]["mass_scale"] == [1.0, 1.0] and r["mass_kg"] == 0.58
    # One line per rollout: nominal, 2 trials, 1 sweep point per parameter.
    assert "robustness: 1/" in out.err and out.err.count("\n") == 1 + 2 + len(PARAMETERS)
    assert main([*argv, "--sensitivity-steps", "0"]) == 0
    assert "survived            2/2 = 100% (95 % CI 34%-100%)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--ranges", "{dir}/missing.toml"], "cannot read ranges file: no such file"),
        (["--ranges", "{dir}/bad.toml"], "bad.toml: mass_scale: lo must not exceed hi"),
        (["--trials", "0"], "Invalid value for '--trials': 0 is outside 1.."),
        (["--cycles", "0"], "Invalid value for '--cycles': 0 is outside 1.."),
        (["--trials", "nan"], "Invalid value for '--trials': 'nan' is not a whole number"),
        (["--workers", "0"], "Invalid value for '--workers': 0 is outside 1..1024"),
        (["--sensitivity-steps", "-1"], "Invalid value for '--sensitivity-steps': -1 is outside"),
        (["--cycles", "100000"], "--cycles must be 1..1000, got 100000"),
        (["--cycles", "1000"], "--cycles 1000 of 11.782 s is 11782 s of simulation; at most"),
        (["--mass", "1", "--preset", "vrep"], "give either --mass or --preset"),
        (["--preset", "nope"], "unknown preset 'nope'"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    (tmp_path / "bad.toml").write_text("mass_scale = [1.2, 1.0]\n")
    argv = ["robustness", "original", *(a.format(dir=tmp_path) for a in args)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("evogait: error: ") and message in err and err.count("\n") == 1


# --- issue 20: library callers get one line too; edge counts give a result ----------------
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_workers": 0}, r"`num_workers` must be 1\.\.1024 or None, got 0$"),
        ({"num_workers": -3}, r"`num_workers` must be 1\.\.1024 or None, got -3$"),
        ({"num_workers": 1025}, r"`num_workers` must be 1\.\.1024 or None, got 1025$"),
        ({"num_workers": 2.0}, r"`num_workers` must be 1\.\.1024 or None, got 2\.0$"),
        ({"num_workers": True}, r"`num_workers` must be 1\.\.1024 or None, got True$"),
        ({"num_workers": 10**400}, r"got <integer of 401 digits>$"),
        ({"trials": 10**400}, r"`trials` must be 1\.\.10000, got <integer of 401 digits>$"),
        ({"trials": 10_001}, r"`trials` must be 1\.\.10000, got 10001$"),
        ({"seed": 2**63}, r"`seed` must be a non-negative integer <= 2\^63-1, got 9223"),
        ({"sensitivity_steps": -1}, r"`sensitivity_steps` must be 0\.\.50, got -1$"),
        ({"sensitivity_steps": 2.5}, r"`sensitivity_steps` must be 0\.\.50, got 2\.5$"),
        ({"sensitivity_steps": True}, r"`sensitivity_steps` must be 0\.\.50, got True$"),
        ({"num_cycles": 10**400}, r"`num_cycles` must be 1\.\.1000, got <integer of 401 digits>$"),
        ({"num_cycles": 1001}, r"`num_cycles` must be 1\.\.1000, got 1001$"),
        ({"num_cycles": 1000}, r"`num_cycles` 1000 of 11\.782 s is 11782 s of simulation; at mo"),
        ({"num_cycles": 1.0}, r"`num_cycles` must be a positive integer, got 1\.0$"),
    ],
)
def test_bad_counts_are_one_line_input_errors_before_any_rollout(kwargs, message):
    args = {"trials": 1, **kwargs}
    calls = []
    with pytest.raises(InputError, match=message) as err:
        robustness(
            original_gait(), args.pop("trials"), preset("vrep"), progress_fn=calls.append, **args
        )
    assert "\n" not in str(err.value) and calls == []


def test_the_smallest_counts_give_a_result(zero_ranges):
    gait, base = original_gait(), preset("vrep")
    ranges = zero_ranges.model_copy(update={"floor_friction": (0.6, 1.0)})
    r = robustness(gait, 1, base, ranges, num_cycles=1, sensitivity_steps=1, num_workers=1)
    assert r["trials"] == 1 and r["survived"] in (0, 1) and len(r["per_trial"]) == 1
    assert r["sensitivity"]["floor_friction"]["values"] == [0.6]  # one point: the low end
    assert r["sensitivity"]["mass_scale"]["values"] == [1.0]
    assert r["success_ci95"] == list(wilson_interval(r["survived"], 1))
    assert robustness(gait, 1, base, ranges, num_cycles=1, sensitivity_steps=0)["sensitivity"] == {}


def _strict_json(text: str) -> dict:
    """JSON that holds no NaN or infinity (json.loads takes them by default)."""

    def refuse(name: str) -> None:
        raise AssertionError(f"{name} in the JSON output")

    return json.loads(text, parse_constant=refuse)


# In bounds, at their extremes: the physics blows up at once (every rollout unstable),
# or the servos are all but limp (stall 0.01 N m, 0.5 s latency, 1 s goals, full backlash).
EXTREME_ROBOTS = {
    "unstable": "[servo]\nstall_torque_nm = 20.0\nno_load_speed_rad_s = 100.0\n"
    "stiffness_scale = 100.0\narmature_kgm2 = 0.0\nfrictionloss_nm = 0.0\n"
    "compliance_slope = 2\npunch = 1023\ncontrol_period_s = 0.0\nlatency_s = 0.0\n",
    "limp": "[servo]\nstall_torque_nm = 0.01\nno_load_speed_rad_s = 0.1\n"
    "stiffness_scale = 0.01\narmature_kgm2 = 1.0\nfrictionloss_nm = 10.0\nlatency_s = 0.5\n"
    "control_period_s = 1.0\nbacklash_rad = 0.2\n[body]\nfloor_tilt_rad = [0.5, -0.5]\n",
}


@pytest.mark.parametrize("name", sorted(EXTREME_ROBOTS))
def test_an_extreme_robot_file_reports_cleanly(tmp_path, capsys, name):
    robot = tmp_path / "robot.toml"
    robot.write_text(f'robot = "bioloid-a"\n{EXTREME_ROBOTS[name]}')
    argv = ["--robot", str(robot), "--cycles", "1"]
    sweep = ["--trials", "2", "--sensitivity-steps", "1"]
    assert main(["robustness", "fast", *argv, *sweep, "--json"]) == 0
    out = capsys.readouterr()
    r = _strict_json(out.out)
    assert "Traceback" not in out.err and r["success_rate"] == r["survived"] / 2
    if name == "unstable":  # no variant is stable: none survives, no speed is a number
        assert r["survived"] == 0 and r["nominal"]["survived"] is False
        assert all(all(s["fell"]) for s in r["sensitivity"].values())
        assert r["nominal"]["speed_m_s"] is None and r["speed_m_s"]["median"] is None
    for t in r["per_trial"]:
        assert t["speed_m_s"] is None or math.isfinite(t["speed_m_s"])
    assert main(["robustness", "fast", *argv, *sweep]) == 0
    assert f"survived            {r['survived']}/2 = " in capsys.readouterr().out
    assert main(["simulate", "--gait", "fast", *argv, "--json"]) == 0
    out = capsys.readouterr()
    m = _strict_json(out.out)
    assert "Traceback" not in out.err
    assert m["unstable"] if name == "unstable" else (m["fell"] and not m["unstable"])
    assert main(["simulate", "--gait", "fast", *argv, "--duration", "0.5", "--json"]) == 0
    m = _strict_json(capsys.readouterr().out)
    assert m["play_s"] == 0.5 and (m["speed_m_s"] is None or math.isfinite(m["speed_m_s"]))
    assert main(["simulate", "--gait", "fast", *argv]) == 0
    text = capsys.readouterr().out
    assert ("WARNING: unstable physics" in text) == (name == "unstable")
