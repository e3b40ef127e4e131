"""Reports: every referenced file exists, images show something, numbers are the data."""

from __future__ import annotations

import json
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from evogait.evolve.runner import load_run_config
from evogait.gait import load_gait, original_gait
from evogait.metrics import compute_metrics
from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.sim.rollout import simulate
from evogait.sim.scenario import Scenario
from evogait.viz import report as rep
from evogait.viz.rundata import RunReadError, load_run
from evogait.viz.video import read_video


class _Refs(HTMLParser):
    """Collects src/href attributes and the table's cells."""

    def __init__(self):
        super().__init__()
        self.refs: list[str] = []
        self.cells: list[tuple[str, str]] = []
        self._key: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for name in ("src", "href"):
            if a.get(name):
                self.refs.append(a[name])
        self._key = a.get("data-key") if tag == "td" else None

    def handle_data(self, data):
        if self._key is not None:
            self.cells.append((self._key, data))
            self._key = None


def _parse(index: Path) -> _Refs:
    p = _Refs()
    p.feed(index.read_text())
    return p


def _check_refs(index: Path) -> list[str]:
    refs = _parse(index).refs
    assert refs
    for ref in refs:
        assert "://" not in ref and not ref.startswith("/"), f"not a relative link: {ref}"
        assert (index.parent / ref).is_file(), f"missing: {ref}"
    return refs


def test_report_references_only_files_that_exist(tiny_report):
    refs = _check_refs(tiny_report["index"])
    stems = {
        "gait",
        "gait_stages",
        "fitness",
        "progress",
        "distance",
        "y_displacement",
        "z_displacement",
        "path",
        "distance_abs",
    }
    for stem in stems:
        assert f"{stem}.png" in refs and f"{stem}.svg" in refs
    assert "video.mp4" in refs and "gaits/best.json" in refs
    assert {c[0] for c in tiny_report["progress_calls"]} >= {"simulate gaits", "render video"}


def test_report_images_are_not_blank(tiny_report):
    out = tiny_report["out_dir"]
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) == 9
    for png in pngs:
        img = np.asarray(Image.open(png).convert("L"), dtype=float)
        assert img.shape[0] >= 300 and img.shape[1] >= 500, png.name
        assert img.std() > 15, f"{png.name} looks blank"
        assert (img < 100).mean() > 0.002, f"{png.name} has no dark ink"


def test_report_video_shows_original_and_evolved(tiny_report, tiny_run):
    meta, frames = read_video(tiny_report["out_dir"] / "video.mp4")
    cfg = load_run_config(tiny_run)
    period = original_gait(seconds_per_phase=cfg.search.init.seconds_per_phase).period_s
    # Both gaits share the start gait's period; 25 fps over one cycle, both ends included.
    assert frames.shape[0] == int(np.floor(cfg.simulation.num_cycles * period * 25 + 1e-9)) + 1
    assert frames.shape[1:] == (360, 960, 3)
    for panel in (frames[len(frames) // 2, :, :480], frames[len(frames) // 2, :, 480:]):
        assert panel.std() > 20


def test_plotted_series_equal_the_log(tiny_report, tiny_run):
    rows = [json.loads(x) for x in (tiny_run / "metrics.jsonl").read_text().splitlines()]
    lines = {ln.get_label(): ln for ln in tiny_report["figures"]["fitness"].axes[0].get_lines()}
    for key in ("best", "mean", "worst"):
        logged = np.array(
            [np.nan if r[f"{key}_fitness"] is None else r[f"{key}_fitness"] for r in rows]
        )
        np.testing.assert_array_equal(lines[key].get_ydata(), logged)
    top = tiny_report["figures"]["progress"].axes[0].get_lines()
    np.testing.assert_array_equal(top[0].get_ydata(), [r["best_distance_m"] for r in rows])
    np.testing.assert_array_equal(top[1].get_ydata(), [r["best_abs_m"] for r in rows])
    fell = tiny_report["figures"]["progress"].axes[1].patches
    assert [b.get_height() for b in fell] == [r["num_fell"] for r in rows]


def _resimulate(run_dir: Path, gait, mass: float) -> dict:
    cfg = load_run_config(run_dir)
    robot = RobotParams(mass_kg=mass, sim_dt=cfg.simulation.sim_dt)
    (traj,) = simulate([gait], Scenario(robot=robot, num_cycles=cfg.simulation.num_cycles))
    z_fall, penalty = pose.fall_limits(build_model(robot))
    return compute_metrics(traj, z_fall, penalty)


def test_table_equals_compute_metrics_of_resimulated_gaits(tiny_report, tiny_run):
    cfg = load_run_config(tiny_run)
    table = tiny_report["table"]
    data = json.loads((tiny_report["out_dir"] / "data.json").read_text())
    assert data["table"] == json.loads(json.dumps(table))
    labels = [r["label"] for r in table]
    assert labels == [
        "original, 0.58 kg",
        "original, 1.30 kg",
        "stage 1 best, 0.58 kg",
        "stage 2 best, 1.30 kg",
    ]
    for row in table:
        if row["kind"] == "original":
            gait = original_gait(seconds_per_phase=cfg.search.init.seconds_per_phase)
        else:
            gait = load_gait(tiny_run / row["source"])
        expected = _resimulate(tiny_run, gait, row["mass_kg"])
        assert {k: row["metrics"][k] for k in expected} == expected, row["label"]
        if row["kind"] == "evolved":  # and the run's own log agrees exactly
            logged = row["logged"]
            assert {k: logged[k] for k in expected} == expected
            assert row["metrics"]["fitness"] == logged["fitness"]
    assert tiny_report["reproduction_notes"] == []
    # The HTML cells are those numbers, formatted.
    cells = _parse(tiny_report["index"]).cells
    per_row = len(rep.TABLE_COLUMNS)
    shown = [table[i] for i in (0, 2, 1, 3)]  # grouped per stage: original, then its best
    for k, row in enumerate(shown):
        for j, (key, _, _) in enumerate(rep.TABLE_COLUMNS):
            assert cells[k * per_row + j] == (key, rep.format_cell(key, row["metrics"]))


def test_format_cell():
    m = {
        "distance_m": 0.12345,
        "fell": True,
        "time_to_fall_s": 3.456,
        "zmp_error_m": 0.0123,
        "dy_m": -0.01,
        "energy_j": None,
    }
    assert rep.format_cell("distance_m", m) == "0.123"
    assert rep.format_cell("fell", m) == "yes, at 3.46 s"
    assert rep.format_cell("zmp_error_m", m) == "12.3"
    assert rep.format_cell("dy_m", m) == "-0.010"
    assert rep.format_cell("energy_j", m) == "n/a"


@pytest.fixture()
def crashed_run(tiny_run, tmp_path):
    """The tiny run as if it had died in stage 2: no best.json, a cut-off last log line."""
    run = tmp_path / "crashed"
    shutil.copytree(tiny_run, run)
    (run / "best.json").unlink()
    (run / "best_stage2.json").unlink()
    lines = (run / "metrics.jsonl").read_text().splitlines()
    (run / "metrics.jsonl").write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:25])
    return run


def test_report_of_a_crashed_run(crashed_run, tmp_path):
    run = load_run(crashed_run)
    assert not run.finished and "unfinished" in run.status()
    assert [b.source for b in run.bests][0] == "best_stage1.json"
    assert run.bests[-1].source.startswith("checkpoints/") and run.bests[-1].stage == 2
    assert any("skipped 1" in n for n in run.notes)
    res = rep.build_report(crashed_run, tmp_path / "r", video=False)
    refs = _check_refs(res["index"])
    assert "video.mp4" not in refs
    assert any(r.startswith("gaits/stage2_best_so_far") for r in refs)
    assert "unfinished" in res["index"].read_text()
    # The checkpoint's best reproduces the fitness the run logged for it.
    best = res["table"][-1]
    assert best["metrics"]["fitness"] == best["logged"]["fitness"]


def test_report_of_a_run_that_has_not_started(tiny_run, tmp_path):
    run = tmp_path / "new"
    run.mkdir()
    shutil.copy(tiny_run / "config.json", run / "config.json")
    (run / "report" / "gaits").mkdir(parents=True)
    (run / "report" / "mine.png").write_bytes(b"not ours")
    (run / "report" / "gaits" / "notes.txt").write_text("not ours either")
    (run / "report" / "gait_stages.png").write_bytes(b"stale")  # from an earlier report
    res = rep.build_report(run, video=False)
    assert res["index"] == run / "report" / "index.html"
    assert (run / "report" / "mine.png").is_file() and (run / "report/gaits/notes.txt").is_file()
    assert not (run / "report" / "gait_stages.png").exists()
    _check_refs(res["index"])
    assert [r["label"] for r in res["table"]] == ["original, 0.58 kg"]
    assert "No generation has been logged yet" in res["index"].read_text()


@pytest.mark.parametrize("make", ["missing", "empty", "corrupt"])
def test_bad_run_directories_raise_one_line(tmp_path, make):
    run = tmp_path / "run"
    if make != "missing":
        run.mkdir()
    if make == "corrupt":
        (run / "config.json").write_text("{not json")
    with pytest.raises(RunReadError) as err:
        rep.build_report(run, tmp_path / "out", video=False)
    assert "\n" not in str(err.value) and str(run) in str(err.value)


def test_comparison_of_two_runs(tiny_run, crashed_run, tmp_path):
    res = rep.build_comparison([tiny_run, crashed_run], tmp_path / "cmp")
    refs = _check_refs(res["index"])
    assert {"gait.png", "distance.png", "distance_abs.png", "fitness.png"} <= set(refs)
    labels = [r["label"] for r in res["table"]]
    # Both runs are named 'tiny': their directory names tell them apart.
    assert labels == [
        "original, 1.30 kg",
        "tiny: stage 2 best, 1.30 kg",
        "crashed: stage 2 best so far (gen 1), 1.30 kg",
    ]
    lines = res["figures"]["fitness"].axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["tiny", "crashed"]
    assert len(lines[1].get_ydata()) == len(lines[0].get_ydata()) - 1


def test_the_report_counts_the_evaluations_and_names_the_servo_model(tiny_run, tiny_report):
    rows = [json.loads(x) for x in (tiny_run / "metrics.jsonl").read_text().splitlines()]
    total = sum(r["num_evals"] for r in rows)
    text = tiny_report["index"].read_text()
    assert f"Each individual on the nominal robot: {total} evaluations logged." in text
    assert "measured servo model" in text


def test_robust_evaluations_are_k_rollouts_per_individual():
    from evogait.evolve.config import parse_config
    from evogait.viz.report import _evaluations

    cfg = parse_config({"robust": {"trials": 4, "aggregate": "cvar", "level": 0.5}})
    rows = [{"num_evals": 10, "trials": 4, "evaluations": 40}] * 3
    text = _evaluations(cfg, rows)
    assert "same 4 random variants" in text and "cvar 0.5" in text and "120 evaluations" in text


def test_the_table_shows_each_gaits_walk_check(tiny_report, tiny_run):
    """Both-feet-off share and verdict per gait, as ``walkcheck.check_of`` of the same
    re-simulated rollout gives them."""
    from evogait.viz.rundata import simulate_entries
    from evogait.walkcheck import check_of

    cells = _parse(tiny_report["index"]).cells
    shown = [v for k, v in cells if k == "airborne_share"]
    verdicts = [v for k, v in cells if k == "walk_check"]
    rows = tiny_report["table"]
    assert 0 < len(shown) == len(verdicts) <= len(rows)
    run = load_run(tiny_run)
    entries = {e.label: e for e in rep._run_entries(run)[0]}
    expected = []
    for row in rows:
        (result,) = simulate_entries([entries[row["label"]]], run.config)
        check = check_of(result.traj, result.z_fall_m)
        assert row["metrics"]["airborne_share"] == check["airborne_share"]
        assert row["metrics"]["walk_check"].startswith("passes" if check["passes"] else "fails: ")
        expected.append((f"{check['airborne_share'] * 100:.2f}", row["metrics"]["walk_check"]))
    assert set(zip(shown, verdicts, strict=True)) <= set(expected)
