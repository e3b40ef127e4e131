"""A run in which every candidate is unstable physics (a robot file with in-bounds but
extreme servo values): `evolve` ends with one summary line saying no candidate was stable
(status 0: the run completed), and `report` and `compare` of it write their pages with
the empty trajectories shown as such."""

from __future__ import annotations

import json

import numpy as np
import pytest
from forge import cli
from tiny_run import TINY

from evogait.robot.file import BOUNDS
from evogait.viz import plots

# Each value inside BOUNDS: the stiffest, strongest, fastest servo without armature.
EXTREME = {
    "stiffness_scale": BOUNDS["servo"]["stiffness_scale"][1],
    "stall_torque_nm": BOUNDS["servo"]["stall_torque_nm"][1],
    "no_load_speed_rad_s": BOUNDS["servo"]["no_load_speed_rad_s"][1],
    "armature_kgm2": BOUNDS["servo"]["armature_kgm2"][0],
}
CONFIG = {**TINY, "population_size": 4, "num_elites": 1, "tournament_size": 2}
CONFIG["stages"] = [{"mass_kg": 0.58, "generations": 2}]


@pytest.fixture(scope="module")
def unstable(tmp_path_factory):
    root = tmp_path_factory.mktemp("unstable")
    robot = root / "extreme.toml"
    robot.write_text(
        'robot = "bioloid-a"\n[servo]\n' + "".join(f"{k} = {v!r}\n" for k, v in EXTREME.items())
    )
    (root / "tiny.json").write_text(json.dumps(CONFIG))
    code, out, err = cli("evolve", str(root / "tiny.json"), "--robot", str(robot),
                         "--out", str(root / "run"))  # fmt: skip
    return root, code, out, err


def test_the_run_ends_with_one_line_saying_no_candidate_was_stable(unstable):
    root, code, out, err = unstable
    assert code == 0 and "Traceback" not in err, err
    (line,) = out.strip().splitlines()
    assert line.startswith("done: no candidate was stable") and "best.json" in line
    rows = [json.loads(x) for x in (root / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [r["best_fitness"] for r in rows] == [None, None]
    assert all(r["num_unstable"] == 4 for r in rows)
    assert (root / "run" / "best.json").is_file()


def test_its_report_shows_the_empty_trajectories_as_such(unstable):
    root = unstable[0]
    code, out, err = cli("report", str(root / "run"), "--no-video", "--out", str(root / "rep"))
    assert code == 0 and "Traceback" not in err, err
    page = (root / "rep" / "index.html").read_text()
    assert "no candidate was stable" in page
    assert page.count("trajectory is empty") == 2  # the original and the stage best
    # The headline says so too, not "walks 0.000 m (ABS -0.000 m) without falling".
    assert page.count("nowhere: its simulation is unstable") == 2
    assert "without falling" not in page
    data = json.loads((root / "rep" / "data.json").read_text())
    assert [r["metrics"]["unstable"] for r in data["table"]] == [True, True]
    assert (root / "rep" / "distance.png").is_file() and (root / "rep" / "path.svg").is_file()


def test_a_comparison_with_it_shows_its_empty_trajectory_as_such(unstable, tmp_path):
    root = unstable[0]
    stable = tmp_path / "stable"
    (tmp_path / "tiny.json").write_text(json.dumps(CONFIG))
    assert cli("evolve", str(tmp_path / "tiny.json"), "--out", str(stable))[0] == 0
    code, out, err = cli("compare", str(root / "run"), str(stable), "--out", str(tmp_path / "c"))
    assert code == 0 and "Traceback" not in err, err
    page = (tmp_path / "c" / "index.html").read_text()
    assert "no candidate was stable" in page and "trajectory is empty" in page


def test_an_empty_series_is_an_empty_line_named_in_the_legend():
    t = np.linspace(0.0, 1.0, 5)
    full = plots.PathSeries("walks", t, np.c_[t, 0.1 * t, 0.2 + 0 * t], False, 0.5,
                            {"color": "C0", "linestyle": "-"})  # fmt: skip
    empty = plots.PathSeries("unstable", t[:0], np.zeros((0, 3)), False, 0.5,
                             {"color": "C1", "linestyle": "-"})  # fmt: skip
    for fig in (plots.plot_over_time([full, empty], "distance"), plots.plot_path([full, empty])):
        ax = fig.axes[0]
        lines = [ln for ln in ax.get_lines() if ln.get_label() and ln.get_label()[0] != "_"]
        assert [ln.get_label() for ln in lines] == ["walks", "unstable" + plots.NO_SAMPLES]
        assert len(lines[1].get_xdata()) == 0
    xy = plots.plot_path([full, empty]).axes[0].get_lines()[0].get_xydata()
    np.testing.assert_array_equal(xy, full.p_pos[:, :2])
    # Only empty series: the figure is still drawn, over one period.
    fig = plots.plot_over_time([empty], "z", max_cycles=3)
    assert fig.axes[0].get_xlim() == (0.0, 1.5)
