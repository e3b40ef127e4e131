"""One rule for every writer (evogait.outputs.check_output): an existing output needs
--force; even with --force a command never writes onto one of its own inputs, nor among
the files of a run directory. Each refusal is one stderr line, exit 2, before any work,
and leaves every file as it was."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from evogait.cli import main
from evogait.evolve.config import parse_config
from evogait.evolve.runner import create_run, run_evolution
from evogait.outputs import OutputError, OutputExistsError, check_output, run_dir_of

# 6 individuals, 1 cycle of the original played 4.3x faster, 2 generations of NSGA-II.
NSGA = {
    "name": "nsga",
    "strategy": "nsga2",
    "population_size": 6,
    "num_cycles": 1,
    "init": {"seconds_per_phase": 0.2},
    "stages": [{"mass_kg": 0.58, "generations": 2}],
}


def digest(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` and its SHA-256: what 'left as it was' means."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def nsga_run(tmp_path_factory) -> Path:
    run = create_run(parse_config(NSGA), tmp_path_factory.mktemp("runs") / "nsga")
    run_evolution(run)
    return run


def refused(capsys, *args: str) -> str:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("evogait: error: "), err
    assert "Traceback" not in err
    return lines[0]


# -- the rule itself ---------------------------------------------------------------------


def test_the_rule_on_plain_paths(tmp_path):
    new = tmp_path / "new.json"
    assert check_output(new) == new
    new.write_text("{}")
    with pytest.raises(OutputExistsError):
        check_output(new)
    assert check_output(new, force=True) == new
    with pytest.raises(OutputError, match="input"):
        check_output(new, force=True, inputs=[tmp_path / "." / "new.json"])
    (tmp_path / "link.json").symlink_to(new)
    with pytest.raises(OutputError, match="input"):  # a link to an input is the input
        check_output(tmp_path / "link.json", force=True, inputs=[new])
    with pytest.raises(OutputError, match="does not exist"):
        check_output(tmp_path / "nowhere" / "x.json", force=True)
    with pytest.raises(OutputExistsError, match="folder"):
        check_output(tmp_path, force=True)


def test_nothing_is_written_among_a_run_directorys_files(nsga_run, tmp_path):
    assert run_dir_of(nsga_run / "config.json") == nsga_run.resolve()
    assert run_dir_of(nsga_run / "checkpoints" / "x.npz") == nsga_run.resolve()
    assert run_dir_of(nsga_run / "report" / "index.html") is None  # the report's own folder
    assert run_dir_of(tmp_path / "x.json") is None
    for path in (nsga_run / "config.json", nsga_run / "new.json", nsga_run / "checkpoints" / "a"):
        with pytest.raises(OutputError, match="run directory"):
            check_output(path, force=True)
    with pytest.raises(OutputError, match="run directory"):
        check_output(nsga_run, folder=True, force=True)
    assert check_output(nsga_run / "report", folder=True) == nsga_run / "report"


# -- the commands ------------------------------------------------------------------------


def test_front_never_overwrites_the_runs_own_files(nsga_run, tmp_path, capsys):
    before = digest(nsga_run)
    for name in ("config.json", "best.json", "front_stage1.json", "new.json"):
        for force in ([], ["--force"]):
            out = nsga_run / name
            line = refused(capsys, "front", nsga_run, "--export", 1, "--out", out, *force)
            assert "run directory" in line
    line = refused(capsys, "front", nsga_run, "--plot", nsga_run / "front.png", "--force")
    assert "run directory" in line
    assert digest(nsga_run) == before
    assert main(["front", str(nsga_run)]) == 0  # the run still reads


def test_front_refuses_an_existing_file_without_force(nsga_run, tmp_path, capsys):
    out = tmp_path / "member.json"
    out.write_text("keep me")
    assert "exists" in refused(capsys, "front", nsga_run, "--export", 1, "--out", out)
    assert out.read_text() == "keep me"
    assert main(["front", str(nsga_run), "--export", "1", "--out", str(out), "--force"]) == 0
    assert out.read_text().startswith("{")


def test_report_and_compare_keep_to_their_own_folders(nsga_run, tmp_path, capsys):
    before = digest(nsga_run)
    assert "run directory" in refused(capsys, "report", nsga_run, "--out", nsga_run, "--no-video")
    assert "run directory" in refused(
        capsys, "compare", nsga_run, "--out", nsga_run / "checkpoints", "--force"
    )
    assert digest(nsga_run) == before
    mine = tmp_path / "site"
    mine.mkdir()
    (mine / "index.html").write_text("my own page")
    (mine / "notes.txt").write_text("mine too")
    line = refused(capsys, "compare", nsga_run, "--out", mine)
    assert "not an evogait report" in line and (mine / "index.html").read_text() == "my own page"
    assert main(["compare", str(nsga_run), "--out", str(mine), "--force"]) == 0
    assert (mine / "notes.txt").read_text() == "mine too"  # other names are kept


def test_a_report_folder_is_replaced_by_the_next_report(nsga_run, tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", str(nsga_run), "--out", str(out)]) == 0
    first = (out / "data.json").read_bytes()
    assert main(["compare", str(nsga_run), "--out", str(out)]) == 0  # an earlier report
    assert (out / "data.json").read_bytes() == first


def test_plot_and_video_refuse_an_existing_output_without_force(tmp_path, capsys):
    for cmd, name in (("plot", "g.png"), ("video", "g.mp4")):
        out = tmp_path / name
        out.write_text("keep me")
        assert "exists" in refused(capsys, cmd, "original", "--out", out)
        assert out.read_text() == "keep me"
    assert main(["plot", "original", "--out", str(tmp_path / "g.png"), "--force"]) == 0
    assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"


def test_export_import_record_pose_never_write_onto_their_inputs(tmp_path, capsys):
    gait = tmp_path / "g.json"
    assert main(["export", "ready", "--format", "mtn", "--out", str(tmp_path / "g.mtn")]) == 0
    mtn = tmp_path / "g.mtn"
    assert main(["import", str(mtn), "--pages", "1-1", "--out", str(gait)]) == 0
    before = digest(tmp_path)
    cal = tmp_path / "cal.json"
    cases = [
        ["export", gait, "--format", "mtn", "--out", gait, "--force"],
        ["import", mtn, "--pages", "1-1", "--out", mtn, "--force"],
        ["record", gait, "--port", "/dev/null-evogait", "--out", gait, "--force"],
    ]
    for args in cases:
        assert "input" in refused(capsys, *args)
    assert digest(tmp_path) == before
    cal.write_text("{}")
    line = refused(
        capsys, "pose", "--port", "/dev/null-evogait", "--calibration", cal,
        "--save-calibration", cal, "--force",
    )  # fmt: skip
    assert "input" in line or "calibration" in line  # refused before the port is opened
    assert cal.read_text() == "{}"
