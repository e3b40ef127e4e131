"""Validation of a config table with one error line: ``ConfigError`` and ``validate_section``.

A pydantic error becomes one line naming the source and the key as the user wrote it
(``labels`` map key paths to flags or to the spelling of a moved key).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from evogait.checks import short_repr
from evogait.errors import InputError

_M = TypeVar("_M", bound=BaseModel)


class ConfigError(InputError, ValueError):
    """A config that cannot be used; the message is one line naming the key."""


def _loc(parts: tuple[Any, ...]) -> str:
    """('stages', 0, 'mass_kg') -> 'stages[0].mass_kg'."""
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else f".{part}" if text else str(part)
    return text


def _label(loc: str, labels: Mapping[str, str]) -> str:
    """``loc`` with its longest labelled prefix replaced ('search.init.gait' -> 'init.gait').

    A label's list indices are written [*] and stand for any index.
    """
    for key in sorted(labels, key=len, reverse=True):
        pattern = re.escape(key).replace(re.escape("[*]"), r"\[\d+\]")
        m = re.match(pattern + r"(?=$|[.\[])", loc)
        if m:
            return labels[key] + loc[m.end() :]
    return loc


def _whole_section(err: Any) -> bool:
    """An error of a section's own check (e.g. num_elites vs population_size): the input
    is the whole section, not worth repeating."""
    return err["type"] == "value_error" and isinstance(err.get("input"), Mapping)


def _one_line(exc: ValidationError, source: str, labels: Mapping[str, str] | None = None) -> str:
    err = exc.errors(include_url=False)[0]
    loc = _label(_loc(err["loc"]), labels or {})
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif err["loc"] and err["type"] != "missing" and not _whole_section(err):
        msg += f", got {short_repr(err.get('input'))}"
    return f"{source}: {loc}: {msg}".replace("\n", " ") if loc else f"{source}: {msg}"


def validate_section(
    model: type[_M], data: Any, source: str, labels: Mapping[str, str] | None = None
) -> _M:
    """``model`` validated from ``data``, else one ConfigError line naming ``source``.

    Args:
      model: the pydantic section (``RunConfig``, ``FitnessConfig``, ``SimulateOptions``).
      data: the table, as a config file or the command line gives it.
      source: what to name in the message (a file, "command line", an environment).
      labels: dotted field name -> what the user called it (a flag), if not the field.

    Returns:
      The validated section.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_one_line(exc, source, labels)) from None
