"""Readers of a run directory whose newest checkpoint is damaged (``evogait front``,
``repertoire``, ``report``) fall back to the newest intact one as ``evogait resume``
does, and say so: one warning line on stderr per checkpoint passed over, naming it and
the one used, in resume's words (``checkpoint.latest_intact``). Their output is the
older checkpoint's: what they print with the damaged one removed."""

from __future__ import annotations

import contextlib
import shutil

import pytest
from test_pareto import NSGA_RUN as PARETO_RUN
from test_repertoire_cli import QD_RUN as REPERTOIRE_RUN

from evogait.cli import main
from evogait.evolve.checkpoint import list_checkpoints

GA_RUN = {
    "name": "fallback",
    "population_size": 6,
    "num_elites": 1,
    "tournament_size": 2,
    "num_cycles": 1,
    "init": {"seconds_per_phase": 0.2},
    "stages": [{"mass_kg": 0.58, "generations": 6}],
}
# The front and repertoire commands' runs, shortened: those of their own tests.
NSGA_RUN = PARETO_RUN
QD_RUN = {**REPERTOIRE_RUN, "simulation": {"duration_s": 1.0}}


def _make(tmp_path_factory, name: str, config: dict, stop_after: int | None = None):
    from evogait.evolve.config import parse_config
    from evogait.evolve.runner import create_run, run_evolution

    run_dir = tmp_path_factory.mktemp("runs") / name
    create_run(parse_config(config), run_dir)

    def stop(row: dict) -> None:
        if stop_after is not None and row["generation"] == stop_after:
            raise KeyboardInterrupt

    with contextlib.suppress(KeyboardInterrupt):
        run_evolution(run_dir, progress_fn=stop)
    return run_dir


@pytest.fixture(scope="module")
def ga_run(tmp_path_factory):
    """A GA run stopped after its generation 3: stage 1 unfinished, 3 checkpoints."""
    return _make(tmp_path_factory, "ga", GA_RUN, stop_after=3)


@pytest.fixture(scope="module")
def nsga_run(tmp_path_factory):
    return _make(tmp_path_factory, "nsga", NSGA_RUN)


@pytest.fixture(scope="module")
def qd_run(tmp_path_factory):
    return _make(tmp_path_factory, "qd", QD_RUN)


def _copies(run_dir, tmp_path, num_damaged: int = 1):
    """(a copy whose newest ``num_damaged`` checkpoints are truncated, a copy without
    them, the damaged names, the name of the newest intact one)."""
    damaged, trimmed = tmp_path / "damaged" / run_dir.name, tmp_path / "trimmed" / run_dir.name
    for copy in (damaged, trimmed):
        shutil.copytree(run_dir, copy)
    names = [p.name for p in list_checkpoints(run_dir)]
    assert len(names) > num_damaged
    for name in names[-num_damaged:]:
        path = damaged / "checkpoints" / name
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        (trimmed / "checkpoints" / name).unlink()
    return damaged, trimmed, names[-num_damaged:], names[-num_damaged - 1]


def _cli(capsys, *args) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _warnings(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("evogait: warning: ")]


def _assert_warned(err: str, damaged: list[str], used: str) -> None:
    lines = _warnings(err)
    assert len(lines) == len(damaged), err
    for line, name in zip(lines, sorted(damaged, reverse=True), strict=True):  # newest first
        assert name in line and line.endswith(f"; using the older {used}"), line


# ------------------------------------------------------------------ front, repertoire
@pytest.mark.parametrize("num_damaged", [1, 2])
def test_front_falls_back_with_a_warning(nsga_run, tmp_path, capsys, num_damaged):
    damaged, trimmed, names, used = _copies(nsga_run, tmp_path, num_damaged)
    code, out, err = _cli(capsys, "front", damaged)
    assert code == 0, err
    _assert_warned(err, names, used)
    assert f"({used})" in out.splitlines()[0]
    code, expected, plain = _cli(capsys, "front", trimmed)
    assert code == 0 and _warnings(plain) == []
    assert out == expected  # the older checkpoint's front, number for number


@pytest.mark.parametrize("as_json", [False, True])
def test_repertoire_falls_back_with_a_warning(qd_run, tmp_path, capsys, as_json):
    damaged, trimmed, names, used = _copies(qd_run, tmp_path)
    flags = ["--json"] if as_json else []
    code, out, err = _cli(capsys, "repertoire", damaged, *flags)
    assert code == 0, err
    _assert_warned(err, names, used)
    code, expected, plain = _cli(capsys, "repertoire", trimmed, *flags)
    assert code == 0 and _warnings(plain) == []
    assert out.replace(str(damaged), str(trimmed)) == expected
    assert used in out


@pytest.mark.parametrize("command", ["front", "repertoire"])
def test_an_intact_newest_checkpoint_gives_no_warning(nsga_run, qd_run, capsys, command):
    run = nsga_run if command == "front" else qd_run
    code, _, err = _cli(capsys, command, run)
    assert code == 0 and _warnings(err) == [], err


@pytest.mark.parametrize("command", ["front", "repertoire"])
def test_no_intact_checkpoint_is_one_line_and_status_2(nsga_run, qd_run, tmp_path, capsys, command):
    run = nsga_run if command == "front" else qd_run
    damaged = tmp_path / run.name
    shutil.copytree(run, damaged)
    for path in list_checkpoints(damaged):
        path.write_bytes(path.read_bytes()[:100])
    code, out, err = _cli(capsys, command, damaged)
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith("evogait: error: ") and "no intact checkpoint" in lines[0]


# ------------------------------------------------------------------ report, resume
def test_report_falls_back_with_a_warning_as_resume_does(ga_run, tmp_path, capsys):
    damaged, _, names, used = _copies(ga_run, tmp_path)
    out_dir = tmp_path / "rep"
    code, out, err = _cli(capsys, "report", damaged, "--no-video", "--out", out_dir)
    assert code == 0, err
    _assert_warned(err, names, used)
    page = (out_dir / "index.html").read_text()
    gen = int(used.removesuffix(".npz").split("_g")[1])
    assert f"stage 1 best so far (gen {gen})" in page  # the older checkpoint's best
    assert f"best so far (gen {gen + 1})" not in page
    assert names[0] in page  # the report notes it too
    # evogait resume says the same of the same run, and goes on from the older one
    code, _, resumed = _cli(capsys, "resume", damaged)
    assert code == 0, resumed
    assert _warnings(resumed) == _warnings(err)
