"""Forged checkpoints: edit a checkpoint's arrays or header and recompute its digest, as
someone who knows the format can; and the tiny CMA-ES and NSGA-II runs they are made of."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tiny_run import TINY

from evogait.cli import main
from evogait.evolve import checkpoint as ck
from evogait.evolve.config import parse_config
from evogait.evolve.runner import create_run, run_evolution

GENERATIONS = 3
CUT = "s00_g000001.npz"
"""The one checkpoint a cut run keeps: generation 1 of 3 (resume plays generation 2)."""


def tiny_config(strategy: str, **kw):
    stages = [{"mass_kg": 0.58, "generations": GENERATIONS}]
    return parse_config({**TINY, "strategy": strategy, "stages": stages, **kw})


def finished_run(strategy: str, path: Path) -> Path:
    run = create_run(tiny_config(strategy), path)
    run_evolution(run)
    return run


def cut_copy(finished: Path, path: Path) -> Path:
    """``finished`` as it was right after generation 1: that checkpoint only (no older
    one to fall back to), its log rows, no best files."""
    shutil.copytree(finished, path)
    for p in (path / "checkpoints").iterdir():
        if p.name != CUT:
            p.unlink()
    rows = (path / "metrics.jsonl").read_text().splitlines(keepends=True)
    (path / "metrics.jsonl").write_text("".join(rows[:2]))
    for p in path.glob("*.json"):
        if p.name != "config.json":
            p.unlink()
    return path


Edit = Callable[[dict, dict], tuple[dict, dict]]
"""(header, arrays) -> (header, arrays); arrays by member name, 'strategy.<name>' too."""


def read_members(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays.pop("header").tobytes())
    arrays.pop("sha256")
    return header, arrays


def rewrite(path: Path, edit: Edit) -> None:
    """Apply ``edit`` to the checkpoint at ``path`` and write it with a valid digest."""
    header, arrays = edit(*read_members(path))
    raw = json.dumps(header, separators=(",", ":")).encode()
    extra = {k[len("strategy.") :]: v for k, v in arrays.items() if k.startswith("strategy.")}
    none = np.zeros(0)  # a dropped member: the file then lacks it, whatever its digest
    digest = ck._digest(raw, arrays.get("population", none), arrays.get("fitness", none), extra)
    buf = io.BytesIO()
    np.savez(
        buf,
        header=np.frombuffer(raw, dtype=np.uint8),
        sha256=np.frombuffer(digest.encode(), dtype=np.uint8),
        **arrays,
    )
    path.write_bytes(buf.getvalue())


def cli(*args: str) -> tuple[int, str, str]:
    """``evogait ARGS`` in this process: (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def snapshot(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}


def assert_refused(code: int, err: str, *words: str) -> str:
    """Status 2 and one line ``evogait: error: ...`` (warnings aside), no traceback."""
    lines = [x for x in err.strip().splitlines() if not x.startswith("evogait: warning")]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("evogait: error:"), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]
