"""The run directory: created atomically, locked while it runs, verified when reopened.

A run directory holds ``config.json``, ``metrics.jsonl``, ``checkpoints/`` and the best
gait files, all data. Its rules:

- it appears complete or not at all (made as a hidden sibling, then renamed into place);
- one evogait process works in it at a time (an exclusive lock on the directory);
- every checkpoint names the SHA-256 of the config it belongs to, so an edited
  config.json or a checkpoint of another run is refused;
- ``metrics.jsonl`` is only ever appended to; a row already logged for a generation is
  never rewritten, and the rows a checkpoint holds must agree with the log.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from evogait.atomic import atomic_write_json
from evogait.errors import InputError
from evogait.evolve.config import (
    EXECUTION_SECTION,
    MAX_CONFIG_BYTES,
    ConfigError,
    EvaluationConfig,
    RunConfig,
    migrate_config,
    missing_fields,
    parse_config,
)
from evogait.userfile import read_bytes

EXECUTION_KEYS = tuple(EvaluationConfig.model_fields)
"""Config fields that decide where a run is evaluated, never its result (``evaluation``)."""
TIMING_KEYS = frozenset(
    {"evals_per_s", "sim_steps_per_s", "wall_s", "backend", "workers", "worker_restarts"}
)
"""Log-row fields that depend on the machine, not on the run."""
LOG = "metrics.jsonl"
_CREATING = ".creating"


class RunDirError(InputError, ValueError):
    """A run directory that cannot be used as asked; one-line message."""


def config_sha256(data: dict) -> str:
    """Digest of a config mapping as config.json holds it, execution settings left out.

    The execution settings are the ``evaluation`` section, or in the flat layout of
    evogait <= 0.2 the top-level backend, workers and address; everything else is
    hashed as written, so an old run directory keeps the digest its checkpoints name.
    """
    drop = {EXECUTION_SECTION, *EXECUTION_KEYS}
    core = {k: v for k, v in data.items() if k not in drop}
    text = json.dumps(core, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _is_stale_temp(p: Path) -> bool:
    """A temp file left by an atomic write (``.<name>.<random>.tmp``) that was killed."""
    return p.name.startswith(".") and p.name.endswith(".tmp") and p.is_file()


def remove_stale_temps(run_dir: Path) -> list[str]:
    """Delete temp files of killed atomic writes in the run and checkpoint folders."""
    removed = []
    for folder in (Path(run_dir), Path(run_dir) / "checkpoints"):
        if folder.is_dir():
            for p in folder.iterdir():
                if _is_stale_temp(p):
                    p.unlink(missing_ok=True)
                    removed.append(p.name)
    return removed


def make_run_dir(cfg: RunConfig, run_dir: Path) -> Path:
    """Make a new run directory holding its config.json; never reuses a non-empty one.

    A directory that holds only temp files of a killed creation counts as empty.
    """
    run_dir = Path(run_dir)
    if (run_dir.exists() or run_dir.is_symlink()) and (
        not run_dir.is_dir() or any(not _is_stale_temp(p) for p in run_dir.iterdir())
    ):
        raise RunDirError(
            f"{run_dir} already exists and is not empty; resume it, or choose another `out_dir`"
        )
    parent = run_dir.absolute().parent
    if not parent.is_dir():
        parent.mkdir(parents=True, exist_ok=True)
    for stale in parent.glob(f".{run_dir.name}.*{_CREATING}"):
        _remove_if_abandoned(stale)
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{run_dir.name}.", suffix=_CREATING))
    lock = os.open(tmp, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(lock, fcntl.LOCK_EX)  # held while it is being made: not abandoned
    try:
        os.chmod(tmp, 0o755)
        atomic_write_json(tmp / "config.json", cfg.model_dump(mode="json"))
        if run_dir.is_dir():
            remove_stale_temps(run_dir)
        os.rename(tmp, run_dir)  # replaces an empty directory; fails on a non-empty one
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if exc.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR):
            raise RunDirError(  # another evogait created it at the same moment
                f"{run_dir} already exists and is not empty; choose another `out_dir`"
            ) from None
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        os.close(lock)
    return run_dir


def _remove_if_abandoned(folder: Path, min_age_s: float = 60.0) -> None:
    """Delete a hidden creation folder whose creator died (unlocked and not recent)."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        if time.time() - folder.stat().st_mtime >= min_age_s:
            shutil.rmtree(folder, ignore_errors=True)
    except OSError:
        pass  # another evogait is creating it right now
    finally:
        os.close(fd)


def read_config(run_dir: Path) -> tuple[RunConfig, str]:
    """The run's config and its digest; RunDirError (one line) if it cannot be used."""
    path = Path(run_dir) / "config.json"
    if not Path(run_dir).is_dir():
        raise RunDirError(f"{run_dir}: no such run directory")
    if not path.is_file():
        raise RunDirError(
            f"{run_dir} is not an evogait run directory (no config.json); "
            "a run killed while it was being created can be created again"
        )
    # The one bounded reader: a regular file (a FIFO would block), of a config's size.
    raw = read_bytes(path, "config.json", MAX_CONFIG_BYTES, RunDirError)
    try:
        data = json.loads(raw.decode("utf-8"))
    except (ValueError, RecursionError):
        raise RunDirError(f"{path}: corrupt config.json") from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: corrupt config.json")
    # A run's config.json holds every field, so that a later evogait with other defaults
    # can never silently change how a resumed run evaluates.
    raw, data = data, migrate_config(data)
    missing = missing_fields(data)
    if missing:
        raise RunDirError(
            f"{path}: written by an older evogait (no {', '.join(missing)}); "
            "resuming or re-simulating it here would not reproduce it"
        )
    try:
        # The digest is of the file as written, whatever its layout.
        return parse_config(data, str(path)), config_sha256(raw)
    except ConfigError as exc:
        raise RunDirError(str(exc)) from None
    except ValueError:
        raise RunDirError(f"{path}: corrupt config.json") from None


def load_run_config(run_dir: Path) -> RunConfig:
    """The run's config (see ``read_config``)."""
    return read_config(run_dir)[0]


class RunLock:
    """An exclusive lock on a run directory for as long as a process works in it."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        fd = os.open(self.run_dir, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise RunDirError(
                    f"{self.run_dir} is in use by another evogait process; "
                    "wait for it to finish or stop it"
                ) from None
            raise
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the lock
            self._fd = None


def _same(a: dict, b: dict) -> bool:
    """Two log rows of one generation agree, machine-dependent timing aside."""
    strip = lambda r: {k: v for k, v in r.items() if k not in TIMING_KEYS}  # noqa: E731
    return strip(a) == strip(b)


class RunLog:
    """``metrics.jsonl``, append-only: one JSON row per generation."""

    def __init__(self, run_dir: Path) -> None:
        self.path = Path(run_dir) / LOG
        self.rows: dict[tuple[int, int], dict] = {}
        self.num_bad = 0
        self._open_line = False
        if self.path.exists() and not self.path.is_file():
            raise RunDirError(f"{self.path} is not a file")
        raw = self.path.read_bytes() if self.path.is_file() else b""
        self.num_bytes = len(raw)
        self._open_line = bool(raw) and not raw.endswith(b"\n")
        rows, self.num_bad = read_rows(raw)
        for row in rows:
            self.rows[(row["stage"], row["generation"])] = row

    def check_against(self, history: list[dict], source: str) -> list[dict]:
        """Rows of ``history`` the log lacks; RunDirError if a logged row disagrees."""
        missing = []
        for h in history:
            key = (h.get("stage"), h.get("generation"))
            logged = self.rows.get(key)
            if logged is None:
                missing.append(h)
            elif not _same(logged, h):
                raise RunDirError(
                    f"{self.path}: stage {key[0]} generation {key[1]} differs from {source}; "
                    "the log and the checkpoint are of different runs (nothing was changed)"
                )
        return missing

    def append(self, rows: list[dict]) -> None:
        """Append the rows not logged yet (a logged equal row is never written twice)."""
        new = []
        for r in rows:
            key = (r["stage"], r["generation"])
            if key in self.rows and _same(self.rows[key], r):
                continue
            self.rows[key] = r
            new.append(json.dumps(r, allow_nan=False) + "\n")
        if not new:
            return
        with open(self.path, "a", encoding="utf-8") as f:
            if self._open_line:  # a line cut short by a kill stays, as a line of its own
                f.write("\n")
                self._open_line = False
            f.write("".join(new))
            f.flush()
            os.fsync(f.fileno())


def read_rows(raw: bytes) -> tuple[list[dict], int]:
    """The log's rows in generation order (the last row of a generation wins).

    Returns:
      (rows, number of lines that are not rows, e.g. one cut short by a kill).
    """
    rows: dict[tuple[int, int], dict] = {}
    bad = 0
    for line in raw.split(b"\n"):
        if not line.strip():
            continue
        try:
            row = json.loads(line.decode("utf-8"))
        except (ValueError, RecursionError):
            bad += 1  # e.g. a line cut short by a crash
            continue
        if (
            isinstance(row, dict)
            and isinstance(row.get("stage"), int)
            and isinstance(row.get("generation"), int)
        ):
            key = (row["stage"], row["generation"])
            rows.pop(key, None)
            rows[key] = row
        else:
            bad += 1
    return sorted(rows.values(), key=lambda r: (r["stage"], r["generation"])), bad


def has_results(run_dir: Path, log: RunLog) -> list[str]:
    """What a run directory already holds beyond its config (log rows, best gaits)."""
    held = []
    if log.num_bytes:
        held.append(f"{LOG} ({len(log.rows)} generations)")
    held += sorted(p.name for p in Path(run_dir).glob("best*.json"))
    return held


__all__ = [
    "EXECUTION_KEYS",
    "RunDirError",
    "RunLock",
    "RunLog",
    "config_sha256",
    "has_results",
    "load_run_config",
    "make_run_dir",
    "read_config",
    "read_rows",
    "remove_stale_temps",
]
