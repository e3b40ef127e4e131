"""The evogait command through a real subprocess: output, JSON, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import pytest


def run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "evogait.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_model_summary_and_xml():
    out = run("model", "--preset", "physical")
    assert out.returncode == 0, out.stderr
    assert "total mass          1.700 kg" in out.stdout
    assert "ID  7  r_hip_yaw" in out.stdout and "zero at 358 ticks" in out.stdout
    xml = run("model", "--mass", "1.3", "--xml")
    model = mujoco.MjModel.from_xml_string(xml.stdout)
    assert model.nu == 18 * 3  # three actuators per servo (robot.actuators)
    assert model.body_subtreemass[1] == pytest.approx(1.3)
    data = json.loads(run("model", "--json").stdout)
    assert data["total_mass_kg"] == pytest.approx(0.58)
    assert [j["id"] for j in data["joints"]] == list(range(1, 19))


def test_simulate_json(tmp_path):
    out = run("simulate", "--cycles", "1", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    for key in (
        "distance_m", "dx_m", "dy_m", "fell", "time_to_fall_s", "abs_m", "zmp_error_m",
        "energy_j", "mass_kg", "cycles", "sim_time_s",
    ):  # fmt: skip
        assert key in result
    assert result["cycles"] == 1 and result["mass_kg"] == 0.58
    assert result["fell"] is False and result["time_to_fall_s"] is None
    assert result["sim_time_s"] == pytest.approx(11.78, abs=0.01)


def test_simulate_a_gait_file(tmp_path):
    from evogait.gait import original_gait, save_gait

    path = save_gait(original_gait().to_matrix(137), tmp_path / "g.json")
    out = run("simulate", "--gait", str(path), "--cycles", "1", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["distance_m"] > 0.05


BAD_GAITS = {
    "not_json.json": "{not json",
    "nan.json": '{"format": "evogait-gait", "format_version": 1, "representation": "matrix",'
    ' "units": "ax12", "period_s": 1.0, "motor_ids": [9], "hold": {},'
    ' "params": {"table": [[NaN, 500]]}}',
    "two_rows.json": '{"format": "evogait-gait", "format_version": 1, "representation":'
    ' "matrix", "units": "ax12", "period_s": 1.0, "motor_ids": [9], "hold": {},'
    ' "params": {"table": [[500, 500], [500, 500]]}}',
    "unknown.json": '{"format": "evogait-gait", "format_version": 1, "representation":'
    ' "spline", "units": "ax12", "period_s": 1.0, "motor_ids": [9], "hold": {},'
    ' "params": {}}',
    "range.json": '{"format": "evogait-gait", "format_version": 1, "representation":'
    ' "matrix", "units": "ax12", "period_s": 1.0, "motor_ids": [9], "hold": {},'
    ' "params": {"table": [[500, 1200]]}}',
    "period.json": '{"format": "evogait-gait", "format_version": 1, "representation":'
    ' "matrix", "units": "ax12", "period_s": 0, "motor_ids": [9], "hold": {},'
    ' "params": {"table": [[500, 500]]}}',
}


@pytest.mark.parametrize("name", sorted(BAD_GAITS))
def test_bad_gait_files_give_one_line_and_status_2(tmp_path, name):
    path = tmp_path / name
    path.write_text(BAD_GAITS[name])
    before = path.read_bytes()
    out = run("simulate", "--gait", str(path), "--cycles", "1")
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("evogait: error:"), out.stderr
    assert "Traceback" not in out.stderr
    assert path.read_bytes() == before  # never touches the input


@pytest.mark.parametrize(
    "args, needle",
    [
        (["simulate", "--preset", "heavy"], "unknown preset"),
        (["simulate", "--mass", "0"], "--mass"),
        (["simulate", "--mass", "-1.5"], "--mass"),
        (["simulate", "--mass", "nan"], "--mass"),
        (["simulate", "--mass", "abc"], "--mass"),
        (["simulate", "--cycles", "0"], "--cycles"),
        (["simulate", "--gait", "no_such_gait"], "no_such_gait"),
        (["simulate", "--moving-speed", "2000"], "--moving-speed"),
        (["model", "--mass", "1", "--preset", "vrep"], "either"),
        (["simulate", "--bogus"], "--bogus"),
        (["fly"], "fly"),
    ],
)
def test_bad_arguments_give_one_line_and_status_2(args, needle):
    out = run(*args)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr


def test_help_works():
    out = run("--help")
    assert out.returncode == 0 and "simulate" in out.stdout
