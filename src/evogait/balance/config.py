"""``[balance]``: the gyro balance law's settings, in run configs and gait files.

A flat section: ``enabled``, one gain per joint group (``law.GAIN_NAMES``, ticks per
ADC count of the filtered rate), the low-pass coefficient and the offset limit. The
gains are a plain vector (``gains()`` / ``with_gains``), so that a later search can
append them to a genome or tune them alone. Off by default: a config or gait without
the section plays as before the gyro existed.

A gait file may carry its own balance as ``meta.balance`` (the same table; keys left
out keep their defaults): ``gait_balance`` reads it.

Example:
  >>> cfg = parse_balance({"enabled": True, "knee": 0.5}, "run.toml")
  >>> cfg.gains()
  (0.5, 0.1, 0.1, 0.1)
  >>> cfg.fixed().gains_q["knee"], cfg.fixed().filter_q
  (128, 128)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, ValidationError

from evogait.balance.law import (
    GAIN_NAMES,
    MAX_GAIN,
    MAX_LIMIT_TICKS,
    FixedLaw,
    Q,
    round_half_away,
)
from evogait.checks import short_repr
from evogait.errors import InputError
from evogait.section import Section

Gain = Annotated[float, Field(ge=-MAX_GAIN, le=MAX_GAIN)]
"""Ticks of offset per ADC count of filtered rate (0.68 counts per deg/s)."""


class BalanceError(InputError, ValueError):
    """A balance table or ``--balance`` value that cannot be used (one line)."""


class BalanceConfig(Section):
    """``[balance]``: gyro feedback to the leg servos while a walking gait plays.

    A positive gain turns the joint against the torso's rotation (``law.SIGNS``); the
    default 0.1 on every group is the mildest of the hand-picked sets measured (at
    1.7 kg, 20 s, the fast and the stock forward walk stay up on 20/20 variants; 0.5 on
    the knees and ankles falls on most).
    """

    enabled: bool = False
    """Apply the law (False: the gait plays open loop, as without a gyro)."""
    knee: Gain = 0.1
    """Knees (IDs 13, 14) per count of pitch rate, ticks per count."""
    ankle_pitch: Gain = 0.1
    """Ankle pitch (IDs 15, 16) per count of pitch rate, ticks per count."""
    hip_roll: Gain = 0.1
    """Hip roll (IDs 9, 10) per count of roll rate, ticks per count."""
    ankle_roll: Gain = 0.1
    """Ankle roll (IDs 17, 18) per count of roll rate, ticks per count."""
    filter: float = Field(0.5, ge=1 / Q, le=1.0)
    """Low-pass coefficient per control period, a in f += a (d - f) (1: no filter; 0.5
    at the 24 ms period: a time constant of about 35 ms)."""
    limit_ticks: int = Field(40, ge=0, le=MAX_LIMIT_TICKS)
    """Largest offset of any servo in ticks (40: 11.7 degrees)."""

    def gains(self) -> tuple[float, ...]:
        """The gains in ``GAIN_NAMES`` order."""
        return tuple(float(getattr(self, name)) for name in GAIN_NAMES)

    def with_gains(self, gains: Sequence[float]) -> BalanceConfig:
        """This config with the gains of ``GAIN_NAMES`` order replaced (validated)."""
        if len(gains) != len(GAIN_NAMES):
            raise BalanceError(f"balance gains: {len(GAIN_NAMES)} numbers, got {len(gains)}")
        values = {name: float(g) for name, g in zip(GAIN_NAMES, gains, strict=True)}
        return parse_balance({**self.model_dump(), **values}, "balance gains")

    def fixed(self) -> FixedLaw:
        """The integer constants of the law (gains and filter rounded to 1/256)."""
        return FixedLaw(
            filter_q=max(1, round_half_away(self.filter * Q)),
            limit=int(self.limit_ticks),
            gains_q={name: round_half_away(getattr(self, name) * Q) for name in GAIN_NAMES},
        )


def parse_balance(data: Any, source: str) -> BalanceConfig:
    """Validate a balance table; BalanceError with one line naming the key."""
    try:
        return BalanceConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = ".".join(str(p) for p in err["loc"])
        msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
        if err["type"] != "extra_forbidden" and err["loc"]:
            msg += f", got {short_repr(err.get('input'))}"
        where = f"{source}: {short_repr(loc, 40).strip(chr(39))}: " if loc else f"{source}: "
        raise BalanceError((where + msg).replace("\n", " ")) from None


def balance_of_meta(meta: Any, source: str) -> BalanceConfig | None:
    """A gait document's ``meta.balance`` as a BalanceConfig (None when it has none)."""
    if not isinstance(meta, Mapping) or "balance" not in meta:
        return None
    return parse_balance(meta["balance"], f"{source}: meta.balance")


def gait_balance(spec: str) -> BalanceConfig | None:
    """The balance a gait carries: a gait file's ``meta.balance``; None for a built-in
    gait or a file without one. ``spec`` is what ``load_gait`` takes (the gait itself
    is validated there)."""
    from evogait.gait import BUILTIN_GAITS
    from evogait.gait.file import MAX_FILE_BYTES, PARSE_DEPTH, GaitFileError
    from evogait.userfile import parse_json, read_text

    if spec in BUILTIN_GAITS:
        return None
    path = Path(spec)
    text = read_text(path, "gait file", MAX_FILE_BYTES, GaitFileError)
    try:
        document = parse_json(text, str(path), GaitFileError, max_depth=PARSE_DEPTH)
    except GaitFileError:
        return None  # load_gait says what is wrong with it
    meta = document.get("meta") if isinstance(document, Mapping) else None
    return balance_of_meta(meta, str(path))


def balance_for(choice: BalanceConfig | str | None, gait_spec: str) -> BalanceConfig:
    """The balance a command plays ``gait_spec`` with, from its ``--balance`` value.

    Args:
      choice: None (no flag): the gait's own ``meta.balance`` if it has one, else off;
        "on": the gait's own gains (else the defaults), enabled; a BalanceConfig: it.
      gait_spec: the gait (built-in name or file) the command plays.
    """
    if isinstance(choice, BalanceConfig):
        return choice
    own = gait_balance(gait_spec)
    if choice is None:
        return own or BalanceConfig()
    if choice != "on":
        raise BalanceError(f"--balance: expected on, off, gains or a file, got {choice!r}")
    return parse_balance({**(own or BalanceConfig()).model_dump(), "enabled": True}, "--balance")


def load_balance(path: str | Path) -> BalanceConfig:
    """A TOML (or .json) file's ``[balance]`` table (or the whole file as that table);
    ``enabled`` defaults to True (the file is asked for to play with it)."""
    from evogait.userfile import load_document

    p = Path(path)
    data = load_document(p, "balance file", 64 * 1024, BalanceError)  # the one bounded reader
    if isinstance(data, Mapping) and "balance" in data:
        data = data["balance"]
        source = f"{p}: [balance]"
    else:
        source = str(p)
    if not isinstance(data, Mapping):
        raise BalanceError(f"{source}: expected a table, got {type(data).__name__}")
    return parse_balance({"enabled": True, **data}, source)
