"""Where a command may write: one rule for every writer of the command line.

An output path is checked before any work (before a port opens or a rollout runs):
its folder must exist; an existing output is refused without ``force``; and, even with
``force``, a command never writes onto one of its own inputs, nor anywhere in the tree
of a run directory (config.json, metrics.jsonl, checkpoints/, tensorboard/, the best
gaits, robot.toml, and any folder below it), which belongs to the run: a run's outputs
go beside it or into a folder of their own. The one exception is the run's own report
folder, ``RUN_DIR/report/``, which ``report`` writes (``report_of``).

    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> check_output(folder / "gait.json").name
    'gait.json'
"""

from __future__ import annotations

import json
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


def is_run_dir(folder: Path) -> bool:
    """Whether ``folder`` is an evogait run directory, by what ``evolve.rundir`` writes.

    Its ``config.json`` is a file and beside it lies the run's log or checkpoint folder,
    or the config itself is a run's (a JSON object with ``stages``, as a run directory
    holds from the moment it appears). Another program's ``config.json`` is not a run.

    Args:
      folder: the folder to look at.

    Returns:
      True for a run directory.
    """
    config = folder / RUN_MARKER
    try:
        if not config.is_file():
            return False
        if (folder / "metrics.jsonl").is_file() or (folder / "checkpoints").is_dir():
            return True
        if config.stat().st_size > MAX_MARKER_BYTES:
            return False
        data = json.loads(config.read_bytes().decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(data, dict) and "stages" in data


MAX_MARKER_BYTES = 1 << 20
"""A config.json larger than this is not read to tell whether it is a run's."""


def run_dir_of(path: str | os.PathLike[str]) -> Path | None:
    """The run directory whose tree ``path`` lies in (any folder above it, links
    resolved), None if it lies outside every run directory.

    Args:
      path: a file or folder that would be written.

    Returns:
      The innermost run directory above ``path``, resolved, or None.
    """
    for folder in Path(path).resolve().parents:
        if is_run_dir(folder):
            return folder
    return None


def check_output(
    path: str | os.PathLike[str],
    force: bool = False,
    folder: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
    report_of: str | os.PathLike[str] | None = None,
) -> Path:
    """Refuse an output path before any work.

    Args:
      path: the file (or, with ``folder``, the folder) the command will write.
      force: allow replacing an existing output (never an input or a run's file).
      folder: the output is a folder; an existing folder is allowed (its files are
        checked by the writer), an existing non-folder is refused.
      inputs: the files the command reads; the output may be none of them.
      report_of: the run whose own report folder (``RUN_DIR/report``) the command
        writes; that folder and what lies below it are the one place in a run's tree
        that may be written (by ``report`` alone).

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
    if run is not None and report_of is not None and _in_report(target, Path(report_of), run):
        run = None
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


def _in_report(target: Path, report_of: Path, run: Path) -> bool:
    """Whether ``target`` lies in the own report folder of ``report_of``, which is ``run``."""
    report = report_of.resolve() / "report"
    return report_of.resolve() == run and report in target.resolve().parents
