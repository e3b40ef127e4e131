"""The Pareto front of a real NSGA-II run: ``evogait front`` (table, export, plot, bad
input), the figure's panels and labels, and its section in ``evogait report``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evogait.cli import main
from evogait.evolve.checkpoint import find_latest, load_checkpoint

NSGA_RUN = {
    "name": "front",
    "strategy": "nsga2",
    "population_size": 8,
    "num_cycles": 1,
    "init": {"seconds_per_phase": 0.2},
    "nsga2": {"objectives": ["dx", "heading", "energy"]},
    "stages": [{"mass_kg": 0.58, "generations": 3}],
}


@pytest.fixture(scope="module")
def nsga_run(tmp_path_factory):
    from evogait.evolve.config import parse_config
    from evogait.evolve.runner import create_run, run_evolution

    run_dir = tmp_path_factory.mktemp("runs") / "front"
    create_run(parse_config(NSGA_RUN), run_dir)
    run_evolution(run_dir)
    return run_dir


def _cli(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_front_prints_the_first_front_of_the_last_checkpoint(nsga_run, capsys):
    code, out, err = _cli(capsys, "front", str(nsga_run))
    assert code == 0, err
    lines = out.splitlines()
    state = load_checkpoint(find_latest(nsga_run))
    rank = state["strategy_state"]["rank"]
    num = int((rank == 0).sum())
    assert lines[0].endswith(f"{num} of 8 on the first front")
    assert lines[1].split()[:2] == ["member", "dx"] and lines[1].split()[-1] == "fell"
    assert len(lines) == 2 + num
    # Rows are best dx first, and their numbers are the checkpoint's.
    dx = [float(line.split()[1]) for line in lines[2:]]
    assert dx == sorted(dx, reverse=True)
    front_dx = state["strategy_state"]["objectives"][rank == 0, 0]
    assert dx == [float(f"{v:.4g}") for v in sorted(front_dx, reverse=True)]


def test_export_writes_the_member_as_a_gait_file_that_replays(nsga_run, tmp_path, capsys):
    from evogait.evolve.nsga2 import load_front
    from evogait.gait import load_gait
    from evogait.viz.rundata import GaitEntry, load_run, simulate_entries

    out = tmp_path / "m1.json"
    code, stdout, err = _cli(capsys, "front", str(nsga_run), "--export", "1", "--out", str(out))
    assert code == 0, err
    assert stdout.splitlines()[-1] == str(out)
    member = load_front(nsga_run)["members"][0]
    doc = json.loads(out.read_text())
    assert doc["meta"]["front_member"] == 1 and doc["meta"]["objectives"] == member["objectives"]
    state = load_checkpoint(find_latest(nsga_run))
    gait = load_gait(out)
    np.testing.assert_array_equal(
        gait.table, np.clip(state["population"][member["index"]], 0, 1023)
    )
    # Re-simulated as the run evaluated it, the file gives the metrics the run logged.
    run = load_run(nsga_run)
    (res,) = simulate_entries([GaitEntry("m1", "evolved", gait, 0.58)], run.config, 1)
    assert res.metrics["dx_m"] == member["metrics"]["dx_m"]
    assert res.metrics["energy_j"] == member["metrics"]["energy_j"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--export", "99", "--out", "x.json"], "member 99 is not on the front"),
        (["--export", "0", "--out", "x.json"], "--export': 0 is outside 1..1000000"),
        (["--export", "1"], "give --export K and --out FILE.json together"),
        (["--export", "1", "--out", "x.txt"], "--out must name a .json gait file"),
        (["--plot", "f.gif"], "--plot must end in .png, .svg or .pdf"),
    ],
)
def test_bad_front_arguments_are_one_line_and_status_2(nsga_run, capsys, args, message):
    code, out, err = _cli(capsys, "front", str(nsga_run), *args)
    assert code == 2 and message in err and err.count("\n") == 1 and out == ""


def test_front_of_a_run_that_is_not_nsga2_or_missing_is_one_line(tiny_run, tmp_path, capsys):
    code, _, err = _cli(capsys, "front", str(tiny_run))
    assert code == 2 and "strategy 'thesis_ga' has no Pareto front" in err
    assert err.count("\n") == 1
    code, _, err = _cli(capsys, "front", str(tmp_path / "nope"))
    assert code == 2 and "no such run directory" in err and err.count("\n") == 1


def test_the_figure_has_a_panel_per_pair_labelled_with_units_and_direction(nsga_run, tmp_path):
    from evogait.evolve.nsga2 import load_front
    from evogait.viz.pareto import plot_front

    doc = load_front(nsga_run)
    fig = plot_front(doc, "RUN")
    axes = fig.axes
    assert len(axes) == 3  # dx-heading, dx-energy, heading-energy
    assert axes[0].get_xlabel() == "dx (m), better →"
    assert axes[0].get_ylabel() == "|heading change| (deg), better ↓"
    assert axes[2].get_xlabel() == "|heading change| (deg), ← better"
    assert axes[2].get_ylabel() == "energy (J), better ↓"
    labels = sorted(int(t.get_text()) for t in axes[0].texts)
    assert labels == list(range(1, len(doc["members"]) + 1))
    grey, front = axes[0].collections[:2]
    assert len(grey.get_offsets()) == 8 and len(front.get_offsets()) == len(doc["members"])
    np.testing.assert_allclose(
        front.get_offsets()[:, 0], [m["objectives"]["dx"] for m in doc["members"]]
    )
    assert "--export K --out member_K.json" in fig._supxlabel.get_text()
    # More than three objectives: the first two only.
    four = {**doc, "objectives": doc["objectives"] + [doc["objectives"][0]]}
    four["population"] = {
        "objectives": [r + r[:1] for r in doc["population"]["objectives"]],
        "rank": doc["population"]["rank"],
    }
    assert len(plot_front(four).axes) == 1


def test_front_plot_writes_an_image(nsga_run, tmp_path, capsys):
    path = tmp_path / "front.png"
    code, out, err = _cli(capsys, "front", str(nsga_run), "--plot", str(path))
    assert code == 0, err
    assert out.splitlines()[-1] == str(path) and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_report_of_an_nsga2_run_shows_its_front(nsga_run, tmp_path):
    from evogait.viz.report import build_report

    res = build_report(nsga_run, tmp_path / "report", video=False)
    assert "pareto" in res["figures"]
    page = (tmp_path / "report" / "index.html").read_text()
    assert "<h2>Pareto front</h2>" in page and 'src="pareto.png"' in page
    assert (tmp_path / "report" / "pareto.png").stat().st_size > 10_000
