"""Every benchmark that writes files follows the one output rule (evogait.outputs): an
existing output is refused without --force, and nothing is ever written in the tree of a
run directory; each refusal is one stderr line, exit 2, before any rollout."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(script: str, *args: object) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "benchmarks" / script), *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _refused(proc: subprocess.CompletedProcess) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


@pytest.fixture
def run(tmp_path) -> Path:
    """A folder with a run directory's signature (config.json of a run, its log) and a
    tensorboard/ folder."""
    run = tmp_path / "run"
    (run / "tensorboard").mkdir(parents=True)
    (run / "config.json").write_text('{"name": "r", "stages": []}\n')
    (run / "metrics.jsonl").write_text("")
    (run / "tensorboard" / "robustness_speeds.png").write_text("the run's")
    (run / "tensorboard" / "o.png").write_text("the run's")
    return run


def test_robustness_plot_never_replaces_figures_without_force(tmp_path):
    figs = tmp_path / "figs"
    figs.mkdir()
    for suffix in (".png", ".svg"):
        (figs / f"robustness_speeds{suffix}").write_text("mine")
        line = _refused(_run("robustness.py", "--trials", "1", "--gait", "f=fast",
                             "--plot", figs))  # fmt: skip
        assert "exists" in line and "--force" in line
        (figs / f"robustness_speeds{suffix}").unlink()
    assert not list(figs.iterdir())


def test_robustness_plot_never_writes_in_a_runs_tree(run):
    for folder in (run, run / "tensorboard"):
        line = _refused(_run("robustness.py", "--trials", "1", "--gait", "f=fast",
                             "--plot", folder, "--force"))  # fmt: skip
        assert "run directory" in line
    assert (run / "tensorboard" / "robustness_speeds.png").read_text() == "the run's"


def test_optimisers_plot_and_out_follow_the_rule(tmp_path, run):
    mine = tmp_path / "mine.png"
    mine.write_text("mine")
    small = ["--tasks", "thesis_058", "--seeds", "1", "--generations", "1"]
    line = _refused(_run("optimisers.py", *small, "--out", tmp_path / "o", "--plot", mine))
    assert "exists" in line and mine.read_text() == "mine"
    target = run / "tensorboard" / "o.png"
    line = _refused(_run("optimisers.py", *small, "--out", tmp_path / "o", "--plot", target,
                         "--force"))  # fmt: skip
    assert "run directory" in line and target.read_text() == "the run's"
    for out in (run / "tensorboard", run / "new"):
        assert "run directory" in _refused(_run("optimisers.py", *small, "--out", out))
    assert sorted(p.name for p in run.iterdir()) == ["config.json", "metrics.jsonl", "tensorboard"]
    assert not (tmp_path / "o").exists()
