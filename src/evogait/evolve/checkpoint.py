"""Atomic checkpoints of a run: one pickle per generation, the latest ones kept."""

from __future__ import annotations

import pickle
import re
from pathlib import Path

from evogait.atomic import atomic_write_bytes

FORMAT = "evogait-checkpoint"
VERSION = 1
_NAME = re.compile(r"^s(\d+)_g(\d{6})\.pkl$")
KEEP_LAST = 3


class CheckpointError(ValueError):
    """A checkpoint that cannot be read; the message is one line."""


def checkpoint_dir(run_dir: Path) -> Path:
    return Path(run_dir) / "checkpoints"


def save_checkpoint(run_dir: Path, state: dict) -> Path:
    """Write ``state`` (must hold 'stage' and 'generation') atomically; prune old ones."""
    folder = checkpoint_dir(run_dir)
    folder.mkdir(exist_ok=True)
    path = folder / f"s{state['stage']:02d}_g{state['generation']:06d}.pkl"
    payload = {"format": FORMAT, "version": VERSION, **state}
    atomic_write_bytes(path, pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL))
    for old in _checkpoints(folder)[:-KEEP_LAST]:
        old.unlink(missing_ok=True)
    return path


def _checkpoints(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    found = [
        (tuple(map(int, m.groups())), p) for p in folder.iterdir() if (m := _NAME.match(p.name))
    ]
    return [p for _, p in sorted(found)]


def find_latest(run_dir: Path) -> Path | None:
    """Path of the highest-numbered checkpoint (stage, then generation), or None."""
    found = _checkpoints(checkpoint_dir(run_dir))
    return found[-1] if found else None


def load_checkpoint(path: Path) -> dict:
    """Read and check a checkpoint; raises CheckpointError (one line) when corrupt."""
    try:
        with open(path, "rb") as f:
            state = pickle.load(f)
    except Exception as exc:  # any unpickling failure means a corrupt file
        raise CheckpointError(f"{path}: corrupt checkpoint ({type(exc).__name__})") from None
    keys = {"stage", "generation", "population", "fitness", "metrics", "history", "stage_bests"}
    if not isinstance(state, dict) or state.get("format") != FORMAT or not keys <= set(state):
        raise CheckpointError(f"{path}: not an evogait checkpoint")
    if state.get("version") != VERSION:
        raise CheckpointError(f"{path}: unsupported checkpoint version {state.get('version')}")
    return state
