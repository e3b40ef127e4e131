"""The report's Robustness section: its gaits, numbers equal to robustness(), off by default."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from types import SimpleNamespace

import numpy as np
import pytest

from evogait.errors import InputError
from evogait.evolve.config import parse_config
from evogait.evolve.runner import load_run_config
from evogait.gait import load_gait, original_gait
from evogait.robust import RandomiseConfig, robustness
from evogait.sim.scenario import Scenario
from evogait.viz import robustness as vrob
from evogait.viz.report import build_report

TRIALS = 3


def _json(x):
    return json.loads(json.dumps(x, allow_nan=False))


class _Section(HTMLParser):
    """Rows of the table after <h2>Robustness</h2>: (row label, [(data-key, text), ...])."""

    def __init__(self):
        super().__init__()
        self.rows: list[tuple[str, list[tuple[str, str]]]] = []
        self._in = False
        self._h2 = self._th = False
        self._key: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self._h2 = tag == "h2"
        if self._in and tag == "th" and a.get("scope") == "row":
            self._th = True
        self._key = a.get("data-key") if self._in and tag == "td" else None

    def handle_data(self, data):
        if self._h2:
            self._in = data == "Robustness"
            self._h2 = False
        elif self._th:
            self.rows.append((data, []))
            self._th = False
        elif self._key is not None:
            self.rows[-1][1].append((self._key, data))
            self._key = None


def _section_rows(index) -> list:
    p = _Section()
    p.feed(index.read_text())
    return p.rows


def cli(*args):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run(
        [sys.executable, "-m", "evogait.cli", *map(str, args)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def robust_report(tiny_run, tmp_path_factory):
    calls = []
    out = tmp_path_factory.mktemp("robust_report")
    res = build_report(
        tiny_run, out, lambda *a: calls.append(a), video=False, robustness_trials=TRIALS
    )
    res["progress_calls"] = calls
    return res


def _expected(run_dir, label: str, source: str, mass_kg: float) -> dict:
    """robustness() called directly: the run's gait, robot, cycles, seed, default ranges."""
    cfg = load_run_config(run_dir)
    sim = cfg.simulation
    if label.startswith("original"):
        gait = original_gait(seconds_per_phase=cfg.search.init.seconds_per_phase)
    else:
        gait = load_gait(run_dir / source)
    base = Scenario.for_robot(
        mass_kg,
        robot=sim.robot,
        num_cycles=sim.num_cycles,
        moving_speed=sim.moving_speed,
        sim_dt=sim.sim_dt,
    ).robot
    return robustness(
        gait, TRIALS, base, RandomiseConfig(), cfg.seed, num_cycles=sim.num_cycles,
        sensitivity_steps=0,
    )  # fmt: skip


def test_section_shows_the_start_gait_and_every_stage_best_at_its_mass(robust_report):
    rows = _section_rows(robust_report["index"])
    assert [label for label, _ in rows] == [
        "original, 0.58 kg",
        "stage 1 best, 0.58 kg",
        "original, 1.30 kg",
        "stage 2 best, 1.30 kg",
    ]
    data = json.loads((robust_report["out_dir"] / "data.json").read_text())["robustness"]
    assert [g["source"] for g in data["gaits"]][1::2] == ["best_stage1.json", "best_stage2.json"]
    assert data["ranges"] == _json(RandomiseConfig().model_dump(mode="json"))
    assert (robust_report["out_dir"] / "robustness.png").is_file()
    assert "the default ranges" in robust_report["index"].read_text()


def test_numbers_equal_robustness_called_directly(robust_report, tiny_run):
    data = json.loads((robust_report["out_dir"] / "data.json").read_text())["robustness"]
    rows = dict(_section_rows(robust_report["index"]))
    table = {r["label"]: r for r in robust_report["table"]}
    for g in data["gaits"]:
        expected = _expected(tiny_run, g["label"], g["source"], g["mass_kg"])
        assert {k: g[k] for k in expected} == _json(expected), g["label"]
        assert rows[g["label"]] == vrob.cells(expected)
        # The nominal trial is the report's own re-simulation of the gait.
        assert expected["nominal"]["dx_m"] == table[g["label"]]["metrics"]["dx_m"]
        assert expected["mass_kg"] == g["mass_kg"]


def test_figure_plots_survival_and_every_trial(robust_report):
    fig = robust_report["figures"]["robustness"]
    left, right = fig.axes[:2]
    results = robust_report["robustness"]
    points = [c.lines[0].get_ydata()[0] for c in left.containers]
    assert points == [100 * r.result["success_rate"] for r in results]
    for c, r in zip(left.containers, results, strict=True):
        lo, hi = r.result["success_ci95"]
        (bar,) = c.lines[2]
        np.testing.assert_allclose(bar.get_segments()[0][:, 1], [100 * lo, 100 * hi])
    dots = np.concatenate(
        [ln.get_ydata() for ln in right.get_lines() if ln.get_marker() in ("o", "x")]
    )
    trial_dx = [t["dx_m"] for r in results for t in r.result["per_trial"]]
    assert sorted(dots) == sorted(trial_dx)


def test_progress_is_reported_per_rollout(robust_report):
    calls = [c for c in robust_report["progress_calls"] if c[0] == "robustness"]
    total = 4 * (TRIALS + 1)  # four gaits, each its trials and the nominal robot
    assert calls[0] == ("robustness", 0, total) and calls[-1] == ("robustness", total, total)
    assert [c[1] for c in calls] == list(range(total + 1))


def test_off_by_default_and_zero_leaves_the_report_as_before(tiny_run, tmp_path):
    plain = cli("report", tiny_run, "--out", tmp_path / "a", "--no-video")
    zero = cli("report", tiny_run, "--out", tmp_path / "b", "--no-video", "--robustness", "0")
    assert plain.returncode == zero.returncode == 0, plain.stderr + zero.stderr
    for name in ("index.html", "data.json"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == sorted(
        p.name for p in (tmp_path / "a").iterdir()
    )
    assert "Robustness" not in (tmp_path / "b" / "index.html").read_text()
    assert "robustness" not in zero.stderr


def test_command_adds_the_section_with_progress(tiny_run, tmp_path):
    res = cli("report", tiny_run, "--out", tmp_path / "r", "--no-video", "--robustness", "2")
    assert res.returncode == 0, res.stderr
    assert "robustness: 12/12" in res.stderr  # 4 gaits x (2 trials + nominal)
    rows = _section_rows(tmp_path / "r" / "index.html")
    assert len(rows) == 4 and all(cells[0] == ("survived", cells[0][1]) for _, cells in rows)
    assert all(cells[0][1].endswith("/2") for _, cells in rows)


@pytest.mark.parametrize("value", ["-1", "1001", "abc", "2.5"])
def test_bad_trial_count_exits_2_with_one_line(tiny_run, tmp_path, value):
    res = cli("report", tiny_run, "--out", tmp_path / "r", "--no-video", "--robustness", value)
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "--robustness" in res.stderr
    assert not (tmp_path / "r").exists()


def test_library_refuses_a_bad_trial_count(tiny_run, tmp_path):
    for bad in (-1, 1001, True, 2.0):
        with pytest.raises(InputError, match="robustness_trials"):
            build_report(tiny_run, tmp_path / "r", video=False, robustness_trials=bad)


def test_a_robust_run_is_tested_on_its_own_ranges_any_other_on_the_defaults():
    mine = RandomiseConfig(mass_scale=(1.0, 1.0))
    robust = parse_config({"robust": {"trials": 2}, "randomise": mine.model_dump(mode="json")})
    assert vrob.run_ranges(SimpleNamespace(config=robust)) == (mine, True)
    nominal = parse_config({"randomise": mine.model_dump(mode="json")})  # decides nothing
    assert vrob.run_ranges(SimpleNamespace(config=nominal)) == (RandomiseConfig(), False)
