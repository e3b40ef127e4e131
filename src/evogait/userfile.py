"""The one bounded reader of every user file: a regular file, a size, a depth, one line.

Every file a user names, on the command line or inside another file (a set's ``base``,
a plan's ``set``, a set TOML's gait files, ``stock:FILE.mtn``), is read here:

- ``read_bytes``: only a regular file is opened, checked with ``os.stat`` before it is
  opened (a FIFO or a device would block in ``open`` or read for ever) and again on the
  descriptor, opened non-blocking (closes the race of a file swapped for a FIFO);
  larger than ``max_bytes`` is refused before reading, and no more than that is read.
- ``read_text``: that, decoded as UTF-8 (a leading byte-order mark dropped).
- ``parse_json`` / ``parse_toml``: a document nested deeper than ``max_depth``
  (``MAX_DEPTH``) is refused before the parser recurses (the parsers raise
  ``RecursionError`` on deep nesting); a syntax error, an integer of more digits than
  Python converts (4300) and the errors of the caller's parse hooks become one line.
- ``load_json`` / ``load_toml`` / ``load_document``: read and parse in one call.

Every failure is the caller's ``error`` class with one line naming the file.
"""

from __future__ import annotations

import json
import os
import re
import stat
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from evogait.errors import InputError

MAX_DEPTH = 64
"""Deepest nesting of a parsed document (arrays, objects and tables); evogait's own
files need at most 6."""
SYNTAX = "not valid {kind}: {error}"
"""Default wording of a document that does not parse (``{kind}``: JSON or TOML)."""

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)
_JSON_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')
_TOML_SKIP = re.compile(
    r'"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*', re.S
)
_OPEN = {ord(c): 1 for c in "[{"}
_CLOSE = {ord(c): -1 for c in "]}"}


def shown(path: str | os.PathLike[str]) -> str:
    """A path as messages show it: as is, or its repr (cut to 200) if not printable."""
    text = os.fsdecode(path) if isinstance(path, bytes) else str(path)
    if text.isprintable():
        return text
    text = repr(text)
    return text if len(text) <= 200 else text[:197] + "..."


def _not_regular(mode: int) -> str:
    kind = next((name for test, name in _KINDS if test(mode)), "not a file")
    return f"not a regular file ({kind})"


def read_bytes(
    path: str | os.PathLike[str], what: str, max_bytes: int, error: type[Exception] = InputError
) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``, else one-line ``error``.

    Args:
      path: file to read; a folder, FIFO, socket or device is refused without opening it.
      what: what to call the file in messages, e.g. "gait file".
      max_bytes: largest size accepted, checked before reading (and while reading).
      error: exception class raised with the one-line message.

    Returns:
      The file's bytes.
    """
    name = shown(path)
    try:
        try:
            info = os.stat(path)
        except FileNotFoundError:
            raise error(f"{name}: cannot read {what}: no such file") from None
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{name}: cannot read {what}: {_not_regular(info.st_mode)}")
        if info.st_size > max_bytes:
            raise error(f"{name}: {what} is {info.st_size} bytes; at most {max_bytes} are read")
        flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | os.O_CLOEXEC
        fd = os.open(path, flags)
        try:
            mode = os.fstat(fd).st_mode
            if not stat.S_ISREG(mode):  # swapped for something else since the stat
                raise error(f"{name}: cannot read {what}: {_not_regular(mode)}")
            chunks, size = [], 0
            while size <= max_bytes:
                chunk = os.read(fd, max_bytes + 1 - size)
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
        finally:
            os.close(fd)
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        if isinstance(exc, error):
            raise
        reason = getattr(exc, "strerror", None) or str(exc)
        raise error(f"{name}: cannot read {what}: {reason}") from None
    if size > max_bytes:  # grew while we looked
        raise error(f"{name}: {what} is over {max_bytes} bytes")
    return b"".join(chunks)


def decode_text(data: bytes, source: str, what: str, error: type[Exception] = InputError) -> str:
    """UTF-8 text of ``data`` (a leading byte-order mark dropped), else one-line ``error``.

    Args:
      data: the bytes read.
      source: the file's name in messages.
      what: what to call the file in messages.
      error: exception class raised with the one-line message.

    Returns:
      The decoded text.
    """
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{source}: {what} is not UTF-8 text (byte {exc.start})") from None


def read_text(
    path: str | os.PathLike[str], what: str, max_bytes: int, error: type[Exception] = InputError
) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes``, else one-line ``error``.

    Args:
      path: file to read (``read_bytes``).
      what: what to call the file in messages, e.g. "gait file".
      max_bytes: largest size accepted, checked before reading.
      error: exception class raised with the one-line message.

    Returns:
      The decoded text (a leading UTF-8 byte-order mark is dropped).
    """
    return decode_text(read_bytes(path, what, max_bytes, error), shown(path), what, error)


def _deeper_than(brackets: str, max_depth: int) -> bool:
    """Whether the ``[{`` / ``]}`` of ``brackets`` (in order) nest deeper than max_depth."""
    if brackets.count("[") + brackets.count("{") <= max_depth:
        return False
    import numpy as np

    steps = np.frombuffer(brackets.encode("ascii"), np.uint8)
    depth = np.cumsum(np.where((steps == 91) | (steps == 123), 1, -1))
    return bool(depth.max() > max_depth)


def _only_brackets(text: str) -> str:
    return re.sub(r"[^\[\]{}]+", "", text)


def json_depth_exceeds(text: str, max_depth: int = MAX_DEPTH) -> bool:
    """Whether a JSON text nests arrays and objects deeper than ``max_depth`` (strings
    skipped), found without parsing it."""
    if text.count("[") + text.count("{") <= max_depth:
        return False
    return _deeper_than(_only_brackets(_JSON_STRING.sub("", text)), max_depth)


def toml_depth_exceeds(text: str, max_depth: int = MAX_DEPTH) -> bool:
    """Whether a TOML text nests arrays and inline tables deeper than ``max_depth``
    (strings and comments skipped), found without parsing it."""
    if text.count("[") + text.count("{") <= max_depth:
        return False
    return _deeper_than(_only_brackets(_TOML_SKIP.sub("", text)), max_depth)


def _tree_depth_exceeds(document: Any, max_depth: int) -> bool:
    """Whether a parsed document nests deeper than max_depth (iterative, no recursion)."""
    stack = [(document, 0)]
    while stack:
        obj, depth = stack.pop()
        if isinstance(obj, dict):
            children = obj.values()
        elif isinstance(obj, list):
            children = obj
        else:
            continue
        if depth >= max_depth:
            return True
        stack.extend((child, depth + 1) for child in children if isinstance(child, dict | list))
    return False


def _parse(
    parse: Callable[[], Any],
    kind: str,
    source: str,
    error: type[Exception],
    syntax: str,
) -> Any:
    def fail(why: str) -> Exception:
        return error(f"{source}: {syntax.format(kind=kind, error=why)}".replace("\n", " "))

    try:
        return parse()
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise fail(str(exc)) from None
    except RecursionError:
        raise fail(f"nested too deeply (at most {MAX_DEPTH} levels)") from None
    except ValueError as exc:
        if isinstance(exc, error):
            raise
        if "integer string conversion" in str(exc):
            limit = sys.get_int_max_str_digits() or 4300
            raise fail(f"an integer of more than {limit} digits") from None
        raise error(f"{source}: {exc}".replace("\n", " ")) from None  # a parse hook's


def parse_json(
    text: str,
    source: str,
    error: type[Exception] = InputError,
    *,
    max_depth: int = MAX_DEPTH,
    syntax: str = SYNTAX,
    **hooks: Any,
) -> Any:
    """A JSON document, or one-line ``error`` naming ``source``.

    Args:
      text: the JSON text.
      source: the file's name in messages.
      error: exception class raised with the one-line message.
      max_depth: deepest nesting accepted, checked before parsing.
      syntax: wording of a document that does not parse, with ``{kind}`` and ``{error}``.
      **hooks: ``json.loads`` hooks (``parse_constant`` etc.); a ValueError they raise
        becomes ``"{source}: {its message}"``.

    Returns:
      The parsed document.
    """
    if json_depth_exceeds(text, max_depth):
        why = f"nested too deeply (more than {max_depth} levels)"
        raise error(f"{source}: {syntax.format(kind='JSON', error=why)}")
    return _parse(lambda: json.loads(text, **hooks), "JSON", source, error, syntax)


def parse_toml(
    text: str,
    source: str,
    error: type[Exception] = InputError,
    *,
    max_depth: int = MAX_DEPTH,
    syntax: str = SYNTAX,
    check_tables: bool = True,
) -> dict[str, Any]:
    """A TOML document, or one-line ``error`` naming ``source``.

    Args:
      text: the TOML text.
      source: the file's name in messages.
      error: exception class raised with the one-line message.
      max_depth: deepest nesting accepted: of brackets before parsing, of the parsed
        tables (dotted keys and headers nest too) after.
      syntax: wording of a document that does not parse, with ``{kind}`` and ``{error}``.
      check_tables: check the parsed tables' depth too; False for a caller whose
        validation names the key nested too deeply (it must not recurse on it).

    Returns:
      The parsed document.
    """
    why = f"nested too deeply (more than {max_depth} levels)"
    if toml_depth_exceeds(text, max_depth):
        raise error(f"{source}: {syntax.format(kind='TOML', error=why)}")
    document = _parse(lambda: tomllib.loads(text), "TOML", source, error, syntax)
    if check_tables and _tree_depth_exceeds(document, max_depth):
        raise error(f"{source}: {syntax.format(kind='TOML', error=why)}")
    return document


def load_json(
    path: str | os.PathLike[str],
    what: str,
    max_bytes: int,
    error: type[Exception] = InputError,
    **options: Any,
) -> Any:
    """``parse_json`` of ``read_text`` (options: those of parse_json)."""
    return parse_json(read_text(path, what, max_bytes, error), shown(path), error, **options)


def load_toml(
    path: str | os.PathLike[str],
    what: str,
    max_bytes: int,
    error: type[Exception] = InputError,
    **options: Any,
) -> dict[str, Any]:
    """``parse_toml`` of ``read_text`` (options: those of parse_toml)."""
    return parse_toml(read_text(path, what, max_bytes, error), shown(path), error, **options)


def load_document(
    path: str | os.PathLike[str],
    what: str,
    max_bytes: int,
    error: type[Exception] = InputError,
    **options: Any,
) -> Any:
    """A file read as JSON if its name ends in ``.json``, else as TOML (configs, ranges,
    balance files); options: those of parse_json / parse_toml."""
    load = load_json if Path(path).suffix == ".json" else load_toml
    return load(path, what, max_bytes, error, **options)
