"""Where a command may write: one rule for every writer of the command line.

An output path is checked before any work (before a port opens or a rollout runs):
its folder must exist; an existing output is refused without ``force``; and, even with
``force``, a command never writes onto one of its own inputs, nor among the files of a
run directory (config.json, metrics.jsonl, checkpoints/, the best gaits, robot.toml),
which belong to the run: a run's outputs go beside it or into a folder of their own
(``report`` writes ``RUN_DIR/report/``).

    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> check_output(folder / "gait.json").name
    'gait.json'
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from evogait.errors import InputError

RUN_MARKER = "config.json"
"""The file that makes a folder a run directory (evolve.rundir)."""


class OutputError(InputError, ValueError):
    """An output path a command may not write: missing folder, an input, a run's file."""


class OutputExistsError(OutputError):
    """The output exists and ``force`` was not given."""


def _same(a: Path, b: Path) -> bool:
    """Whether two paths name the same file (links and ``..`` resolved)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def run_dir_of(path: Path) -> Path | None:
    """The run directory ``path`` would be written into (its folder, or the run of a
    ``checkpoints/`` folder), None if it would land outside every run directory."""
    folder = path.resolve().parent
    for candidate in (folder, folder.parent if folder.name == "checkpoints" else None):
        if candidate is not None and (candidate / RUN_MARKER).is_file():
            return candidate
    return None


def check_output(
    path: str | os.PathLike[str],
    force: bool = False,
    folder: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Refuse an output path before any work.

    Args:
      path: the file (or, with ``folder``, the folder) the command will write.
      force: allow replacing an existing output (never an input or a run's file).
      folder: the output is a folder; an existing folder is allowed (its files are
        checked by the writer), an existing non-folder is refused.
      inputs: the files the command reads; the output may be none of them.

    Returns:
      The path. Raises OutputExistsError or OutputError, one line.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"{path}: folder {path.parent} does not exist")
    for source in inputs:
        if _same(path, Path(source)):
            raise OutputError(f"{path} is an input of this command; write to another file")
    target = path if not folder else path / "x"
    run = run_dir_of(target)
    if run is not None and run == path.resolve():
        raise OutputError(f"{path} is a run directory, whose files are the run's; write beside it")
    if run is not None:
        raise OutputError(
            f"{path} lies among the files of run directory {run}; write beside it instead"
        )
    if folder:
        if path.exists() and not path.is_dir():
            raise OutputExistsError(f"{path} exists and is not a folder")
    elif path.is_dir():
        raise OutputExistsError(f"{path} is a folder; give a file name")
    elif path.exists() and not force:
        raise OutputExistsError(f"{path} exists; pass `force` to overwrite it")
    return path
