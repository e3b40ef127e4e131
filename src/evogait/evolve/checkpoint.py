"""Checkpoints of a run: data only, self-verifying, one file per generation.

A checkpoint is an uncompressed ``.npz`` read with ``allow_pickle=False``: the arrays
``population`` and ``fitness``, a UTF-8 JSON ``header`` (format, version, stage,
generation, metrics, history, stage bests and the SHA-256 of the config it belongs to),
the numeric arrays of a strategy's own state (``strategy_state``, members
``strategy.<name>``; none for the thesis GA, whose checkpoints are unchanged) and
``sha256``, the digest of all of them. Opening one never runs code; a bit flip
anywhere fails the digest. Checkpoints of evogait <= 0.1 were pickles (``.pkl``): they are
read only when the caller opts in (``allow_pickle=True``), since unpickling a crafted file
runs arbitrary code.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from evogait.atomic import atomic_write_bytes
from evogait.errors import InputError
from evogait.userfile import read_bytes

FORMAT = "evogait-checkpoint"
VERSION = 2
KEEP_LAST = 3
_NAME = re.compile(r"^s(\d{2,})_g(\d{6,})\.(npz|pkl)$")
_MEMBERS = {"header.npy", "population.npy", "fitness.npy", "sha256.npy"}
_HEADER_KEYS = {"stage", "generation", "metrics", "history", "stage_bests", "config_sha256"}
_STRATEGY = re.compile(r"^strategy\.([a-z][a-z0-9_]{0,31})\.npy$")
_MAX_BYTES = 1 << 30  # far above any population a machine can evaluate


class CheckpointError(InputError, ValueError):
    """A checkpoint that cannot be used; the message is one line."""


class DamagedCheckpointError(CheckpointError):
    """Unreadable or failing its digest: an older intact checkpoint may stand in."""


def checkpoint_dir(run_dir: Path) -> Path:
    return Path(run_dir) / "checkpoints"


def _digest(
    header: bytes,
    population: np.ndarray,
    fitness: np.ndarray,
    extra: dict[str, np.ndarray] | None = None,
) -> str:
    h = hashlib.sha256(f"{FORMAT}/{VERSION}\n".encode())
    h.update(len(header).to_bytes(8, "little") + header)
    for a in (population, fitness):
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    for name in sorted(extra or {}):  # none: the digest of a thesis-GA checkpoint
        a = extra[name]
        h.update(f"strategy.{name}{a.dtype.str}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def save_checkpoint(run_dir: Path, state: dict, config_sha256: str) -> Path:
    """Write ``state`` atomically and prune all but the newest KEEP_LAST checkpoints.

    Args:
      run_dir: the run directory.
      state: 'stage', 'generation', 'population' (P, M, T), 'fitness' (P,), 'metrics'
        (P dicts), 'history' (log rows so far) and 'stage_bests' (gait documents);
        optionally 'strategy_state', a strategy's own numeric arrays by name, and
        'start', the score of the stage's start gait (a JSON dict, kept in the header).
      config_sha256: digest of the run's config (``rundir.config_sha256``).
    """
    folder = checkpoint_dir(run_dir)
    folder.mkdir(exist_ok=True)
    population = np.ascontiguousarray(state["population"])
    fitness = np.ascontiguousarray(state["fitness"], dtype=np.float64)
    header = {
        "format": FORMAT,
        "version": VERSION,
        "stage": int(state["stage"]),
        "generation": int(state["generation"]),
        "config_sha256": config_sha256,
        "metrics": state["metrics"],
        "history": state["history"],
        "stage_bests": state["stage_bests"],
    }
    if state.get("start") is not None:  # the stage's start gait's score (search.keep_start)
        header["start"] = state["start"]
    extra = {}
    for name, a in (state.get("strategy_state") or {}).items():
        a = np.array(a, order="C")  # a copy that keeps 0-d arrays 0-d
        if not _STRATEGY.match(f"strategy.{name}.npy") or a.dtype.kind not in "iuf":
            raise ValueError(f"strategy state {name!r}: not a named numeric array")
        extra[name] = a
    header_bytes = json.dumps(header, separators=(",", ":")).encode()
    digest = _digest(header_bytes, population, fitness, extra)
    buf = io.BytesIO()
    np.savez(
        buf,
        header=np.frombuffer(header_bytes, dtype=np.uint8),
        population=population,
        fitness=fitness,
        sha256=np.frombuffer(digest.encode(), dtype=np.uint8),
        **{f"strategy.{name}": a for name, a in extra.items()},
    )
    path = folder / f"s{header['stage']:02d}_g{header['generation']:06d}.npz"
    atomic_write_bytes(path, buf.getvalue())
    for old in [p for p in list_checkpoints(run_dir) if p.suffix == ".npz"][:-KEEP_LAST]:
        old.unlink(missing_ok=True)
    return path


def list_checkpoints(run_dir: Path) -> list[Path]:
    """Checkpoint files, oldest first (stage, then generation; .npz after .pkl)."""
    folder = checkpoint_dir(run_dir)
    if not folder.is_dir():
        return []
    found = []
    for p in folder.iterdir():
        if (m := _NAME.match(p.name)) and p.is_file():
            found.append(((int(m[1]), int(m[2]), m[3] == "npz"), p))
    return [p for _, p in sorted(found)]


def find_latest(run_dir: Path) -> Path | None:
    """The newest checkpoint file (not checked), or None."""
    found = list_checkpoints(run_dir)
    return found[-1] if found else None


def load_checkpoint(path: Path, *, allow_pickle: bool = False) -> dict:
    """Read and verify one checkpoint.

    Returns:
      The state dict of ``save_checkpoint`` plus 'config_sha256' (None for a legacy
      pickle). Raises DamagedCheckpointError when it is unreadable or fails its digest, and
      CheckpointError for a legacy pickle without ``allow_pickle`` or an unknown version.
    """
    path = Path(path)
    if path.suffix == ".pkl":
        if not allow_pickle:
            raise CheckpointError(
                f"{path}: pickle checkpoint of an older evogait; unpickling can run code, "
                "so it is read only with `allow_pickle` (for files from a source you trust)"
            )
        return _load_pickle(path)
    try:
        if path.stat().st_size > _MAX_BYTES:
            raise DamagedCheckpointError(f"{path}: damaged checkpoint (larger than 1 GiB)")
        raw = read_bytes(path, "checkpoint", _MAX_BYTES, DamagedCheckpointError)  # regular file
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            infos = z.infolist()
            names = {i.filename for i in infos}
            stored = all(i.compress_type == zipfile.ZIP_STORED for i in infos)
            extra_names = {n for n in names - _MEMBERS if _STRATEGY.match(n)}
            if names != _MEMBERS | extra_names or len(infos) != len(names) or not stored:
                raise DamagedCheckpointError(f"{path}: damaged checkpoint (unexpected contents)")
            if sum(i.file_size for i in infos) > len(raw):
                raise DamagedCheckpointError(f"{path}: damaged checkpoint (inconsistent sizes)")
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            arrays = {k: z[k] for k in ("header", "population", "fitness", "sha256")}
            extra = {_STRATEGY.match(n)[1]: z[n[:-4]] for n in sorted(extra_names)}
    except CheckpointError:
        raise
    except Exception as exc:  # a damaged zip or array raises many kinds of error
        why = f"{type(exc).__name__}: {str(exc).splitlines()[0][:80]}" if str(exc) else ""
        raise DamagedCheckpointError(
            f"{path}: damaged checkpoint ({why or type(exc).__name__})"
        ) from None
    header_bytes = arrays["header"].tobytes()
    pop, fit = arrays["population"], arrays["fitness"]
    if (
        arrays["header"].dtype != np.uint8
        or arrays["sha256"].dtype != np.uint8
        or arrays["sha256"].tobytes().decode("ascii", "replace")
        != _digest(header_bytes, pop, fit, extra)
        or any(a.dtype.kind not in "iuf" for a in extra.values())
    ):
        raise DamagedCheckpointError(f"{path}: damaged checkpoint (content hash does not match)")
    try:
        header = json.loads(header_bytes)
    except ValueError:
        raise DamagedCheckpointError(f"{path}: damaged checkpoint (header is not JSON)") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not an evogait checkpoint")
    if header.get("version") != VERSION:
        raise CheckpointError(f"{path}: unsupported checkpoint version {header.get('version')!r}")
    if not set(header) >= _HEADER_KEYS:
        raise CheckpointError(f"{path}: not an evogait checkpoint (header lacks fields)")
    state = {**header, "population": pop, "fitness": fit, "strategy_state": extra}
    return _checked(path, state)


def _load_pickle(path: Path) -> dict:
    import pickle

    raw = read_bytes(path, "checkpoint", _MAX_BYTES, DamagedCheckpointError)  # regular file
    try:
        state = pickle.loads(raw)
    except Exception as exc:  # any unpickling failure means a damaged file
        raise DamagedCheckpointError(f"{path}: damaged checkpoint ({type(exc).__name__})") from None
    keys = {"stage", "generation", "population", "fitness", "metrics", "history", "stage_bests"}
    if not isinstance(state, dict) or state.get("format") != FORMAT or not keys <= set(state):
        raise CheckpointError(f"{path}: not an evogait checkpoint")
    if state.get("version") != 1:
        raise CheckpointError(f"{path}: unsupported checkpoint version {state.get('version')!r}")
    state = {k: state[k] for k in keys}
    state["population"] = np.asarray(state["population"])
    state["fitness"] = np.asarray(state["fitness"], dtype=np.float64)
    return _checked(path, {**state, "config_sha256": None, "strategy_state": {}})


def _checked(path: Path, state: dict) -> dict:
    """Types and shapes that hold for every checkpoint, whatever its run."""
    pop, fit = state["population"], state["fitness"]
    ok = (
        isinstance(state["stage"], int)
        and isinstance(state["generation"], int)
        and state["stage"] >= 0
        and state["generation"] >= 0
        and pop.ndim == 3
        and pop.dtype.kind in "iuf"
        and bool(np.isfinite(pop).all())
        and fit.shape == (len(pop),)
        and fit.dtype == np.float64
        and isinstance(state["metrics"], list)
        and len(state["metrics"]) == len(pop)
        and all(m is None or isinstance(m, dict) for m in state["metrics"])
        and isinstance(state["history"], list)
        and all(isinstance(r, dict) for r in state["history"])
        and isinstance(state["stage_bests"], list)
        and all(isinstance(b, dict) for b in state["stage_bests"])
    )
    if not ok:
        raise CheckpointError(f"{path}: not an evogait checkpoint (inconsistent contents)")
    return state


def latest_intact(
    run_dir: Path,
    config_sha256: str | None,
    *,
    allow_pickle: bool = False,
    warn_fn: Callable[[str], None] | None = None,
) -> tuple[Path, dict] | None:
    """The newest checkpoint that verifies, falling back past damaged ones.

    Args:
      run_dir: the run directory.
      config_sha256: digest of the run's config; a checkpoint of another config is
        refused (None skips that check, for reading a run whose config is unknown).
      allow_pickle: also read legacy pickle checkpoints (trusted files only).
      warn_fn: told (one line) of each damaged checkpoint passed over, and of a legacy one.

    Returns:
      (path, state), or None when the run has no checkpoint. Raises CheckpointError when
      none is intact, or the newest intact one belongs to another run or cannot be read.
    """
    folder = checkpoint_dir(run_dir)
    if folder.exists() and not folder.is_dir():
        raise CheckpointError(f"{folder} is not a directory")
    found = list_checkpoints(run_dir)
    damaged: list[str] = []
    for path in reversed(found):
        try:
            state = load_checkpoint(path, allow_pickle=allow_pickle)
        except DamagedCheckpointError as exc:
            damaged.append(str(exc))
            continue
        mine = state["config_sha256"]
        if config_sha256 is not None and mine is not None and mine != config_sha256:
            raise CheckpointError(
                f"{path}: belongs to another run (its config differs from config.json)"
            )
        if warn_fn is not None:
            for line in damaged:
                warn_fn(f"{line}; using the older {path.name}")
            if mine is None:
                warn_fn(f"{path}: legacy pickle checkpoint read (allowed by the caller)")
        return path, state
    if damaged:
        raise CheckpointError(
            f"no intact checkpoint in {folder} ({len(damaged)} damaged, newest: {damaged[0]})"
        )
    return None
