"""Errors of the hardware transfer and atomic output files.

Every error derives from ``evogait.errors``: the evogait CLI prints it as one line on
stderr and exits with status 2 (130 for an interrupted playback), never with a traceback.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

from evogait.atomic import atomic_write_text
from evogait.errors import EvogaitError, InputError, Interrupted
from evogait.outputs import OutputExistsError, check_output  # noqa: F401 - re-exported


class HardwareError(EvogaitError):
    """Base of every hardware-transfer error; one line, exit status 2."""


class CalibrationError(HardwareError, InputError):
    """The calibration file is missing, malformed or inconsistent."""


class LimitError(HardwareError, InputError):
    """A gait (or pose) leaves the per-joint limits of the calibration."""


class MotionFileError(HardwareError, InputError):
    """A RoboPlus Motion (.mtn) file cannot be read or written."""


class BusSettingsError(HardwareError, InputError):
    """A bus setting (baud rate, USB latency timer) is not a finite number in its range."""


class PortError(HardwareError):
    """The serial port does not exist or cannot be opened."""


class ServoError(HardwareError):
    """Servos do not answer, or answer with an error status."""


class ConnectionLostError(HardwareError):
    """The bus connection dropped while the robot was moving."""


class PlaybackInterruptedError(HardwareError, Interrupted):
    """Playback was stopped by Ctrl-C (SIGINT) or SIGTERM; torque was switched off (exit 130)."""


def _reason(error: OSError) -> str:
    return error.strerror or str(error) or type(error).__name__


def write_text_atomic(path: str | os.PathLike[str], text: str, force: bool = False) -> Path:
    """Write a text file atomically (temp file + os.replace), refusing to overwrite.

    Args:
      path: destination; its folder must exist.
      text: content, written as UTF-8 (a leading BOM, if wanted, is part of ``text``).
      force: overwrite an existing file.

    Returns:
      The path written. Raises OutputExistsError or HardwareError (a full disk or a
      read-only folder included; old file untouched, no partial file left).
    """
    path = check_output(path, force=force)
    try:
        return atomic_write_text(path, text)
    except OSError as error:
        raise HardwareError(f"{path}: cannot write: {_reason(error)}") from None


def write_tree_atomic(
    folder: str | os.PathLike[str], files: Mapping[str, str], force: bool = False
) -> Path:
    """Write a set of text files into a folder, all or nothing.

    A new folder is built beside the destination and renamed into place. Into an
    existing folder each file is replaced atomically; without ``force`` the call is
    refused if any of the files already exists there (other files are left alone).

    Args:
      folder: destination folder; its parent must exist.
      files: file name -> text.
      force: replace files of the same names in an existing folder.

    Returns:
      The folder written. Raises OutputExistsError or HardwareError (a full disk or a
      read-only folder included; nothing partial is left behind).
    """
    folder = check_output(folder, force=force, folder=True)
    clashes = sorted(name for name in files if (folder / name).exists())
    if clashes and not force:
        raise OutputExistsError(
            f"{folder} already holds {', '.join(clashes)}; pass `force` to overwrite"
        )
    staging: Path | None = None
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
        for name, text in files.items():
            target = staging / name
            with open(target, "w", encoding="utf-8", newline="") as handle:
                handle.write(text)
                handle.flush()
                os.fsync(handle.fileno())
            os.chmod(target, 0o644)
        if not folder.exists():
            os.chmod(staging, 0o755)
            os.replace(staging, folder)
            return folder
        for name in files:
            os.replace(staging / name, folder / name)
    except OSError as error:
        raise HardwareError(f"{folder}: cannot write: {_reason(error)}") from None
    finally:
        if staging is not None and staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    return folder
