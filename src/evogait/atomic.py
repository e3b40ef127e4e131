"""Atomic file writes: a temp file in the same folder, fsync, then os.replace.

A reader (or a crash at any moment) sees either the old file or the complete new one,
never a partial file. Every file evogait writes goes through here. The checked writers
(``write_text_atomic``, ``write_tree_atomic``) first put the path through the one output
rule (``evogait.outputs.check_output``); a tree of files is written whole or not at all.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path

from evogait.errors import EvogaitError
from evogait.outputs import OutputError, OutputExistsError, check_output


class WriteError(EvogaitError):
    """A checked output could not be written (a full disk, a read-only folder); one line,
    exit status 2. Whatever was there before is left as it was."""


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path`` with ``data`` atomically; keeps an old file's mode, else 0644."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o644)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Replace ``path`` with UTF-8 ``text`` atomically (no newline translation)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike[str], obj: object) -> Path:
    """Replace ``path`` with indented JSON (NaN and infinity refused)."""
    return atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def _reason(error: OSError) -> str:
    return error.strerror or str(error) or type(error).__name__


def write_text_atomic(
    path: str | os.PathLike[str],
    text: str,
    force: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Write a text file atomically (temp file + os.replace) under the output rule.

    Args:
      path: destination; its folder must exist.
      text: content, written as UTF-8 (a leading BOM, if wanted, is part of ``text``).
      force: overwrite an existing file (never an input, nor a file of a run's tree).
      inputs: the files the command read; ``path`` may be none of them.

    Returns:
      The path written. Raises OutputExistsError, OutputError or WriteError (a full
      disk or a read-only folder included; old file untouched, no partial file left).
    """
    path = check_output(path, force=force, inputs=inputs)
    try:
        return atomic_write_text(path, text)
    except OSError as error:
        raise WriteError(f"{path}: cannot write: {_reason(error)}") from None


def check_tree(
    folder: str | os.PathLike[str],
    names: Iterable[str],
    force: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Refuse a tree of files before any of it is written: the folder and every file
    under the output rule (``check_output``), each name a plain file name.

    Args:
      folder: destination folder; its parent must exist.
      names: the file names the folder will get.
      force: replace files of the same names in an existing folder.
      inputs: the files the command read; no file of the tree may be one of them.

    Returns:
      The folder. Raises OutputExistsError or OutputError (one line); nothing is written.
    """
    inputs = list(inputs)
    folder = check_output(folder, force=force, folder=True, inputs=inputs)
    names = list(names)
    for name in names:
        if not name or Path(name).name != name or name in (".", ".."):
            raise OutputError(f"{folder}: {name!r} is not a plain file name")
    if not folder.exists():
        return folder
    clashes = sorted(name for name in names if (folder / name).exists())
    if clashes and not force:
        raise OutputExistsError(
            f"{folder} already holds {', '.join(clashes)}; pass `force` to overwrite"
        )
    for name in names:
        target = folder / name
        if target.is_symlink() or (target.exists() and not target.is_file()):
            raise OutputError(f"{target} is not a plain file; move it away first")
        check_output(target, force=True, inputs=inputs)
    return folder


def write_tree_atomic(
    folder: str | os.PathLike[str],
    files: Mapping[str, str],
    force: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Write a set of text files into a folder, whole or not at all.

    Every file is checked first (``check_tree``). A new folder is built beside the
    destination and renamed into place. Into an existing folder the new files are
    staged in a hidden folder inside it and the old ones kept there (hard links) while
    each is replaced; if any step fails, every replaced file gets its old bytes back and
    no new file is left, so the folder is as it was. Other files are left alone.

    Args:
      folder: destination folder; its parent must exist.
      files: file name -> text.
      force: replace files of the same names in an existing folder.
      inputs: the files the command read; no file of the tree may be one of them.

    Returns:
      The folder written. Raises OutputExistsError, OutputError or WriteError (a full
      disk or a read-only folder included; nothing partial is left behind).
    """
    folder = check_tree(folder, files, force=force, inputs=inputs)
    existing = folder.exists()
    staging: Path | None = None
    try:
        parent = folder if existing else folder.parent
        staging = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=parent))
        new = staging / "new" if existing else staging
        new.mkdir(exist_ok=True)
        for name, text in files.items():
            target = new / name
            with open(target, "w", encoding="utf-8", newline="") as handle:
                handle.write(text)
                handle.flush()
                os.fsync(handle.fileno())
            os.chmod(target, 0o644)
        if not existing:
            os.chmod(staging, 0o755)
            os.replace(staging, folder)
            staging = None
            return folder
        _swap_in(folder, new, staging / "old", list(files))
    except OSError as error:
        raise WriteError(f"{folder}: cannot write: {_reason(error)}") from None
    finally:
        if staging is not None and staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    return folder


def _swap_in(folder: Path, new: Path, old: Path, names: list[str]) -> None:
    """Replace ``folder/name`` by ``new/name`` for every name, all or none: the old files
    are kept in ``old`` (hard links, else copies) and put back if any replace fails."""
    old.mkdir()
    kept = []
    for name in names:
        if (folder / name).exists():
            try:
                os.link(folder / name, old / name)
            except OSError:
                shutil.copy2(folder / name, old / name)
            kept.append(name)
    done: list[str] = []
    try:
        for name in names:
            os.replace(new / name, folder / name)
            done.append(name)
    except BaseException:
        for name in reversed(done):
            if name in kept:
                os.replace(old / name, folder / name)
            else:
                (folder / name).unlink(missing_ok=True)
        raise
