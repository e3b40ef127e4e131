"""Steering sets: which gait walks forward, backward, turns and sidesteps.

A ``GaitSet`` maps each of the six ``ROLES`` (the walking blocks of a stock Robotis
motion file) to a gait. Three ways to get one:

- ``builtin_set()``: evogait's own, ``fast`` forward and the steering built-ins
  (``backward``, ``turn-left``, ``turn-right``, ``side-left``, ``side-right``);
- ``stock_set(path)``: the loop pages of a user's stock Type A motion file, imported as
  ``evogait import FILE.mtn --pages A-B`` does (``STOCK_BLOCKS``);
- ``load_set(spec)``: ``builtin``, ``stock:FILE.mtn``, or a TOML file
  ``[gaits] forward = "fast"  backward = "my_back.json" ...`` (gait files are relative
  to the TOML; missing roles are taken from the built-in set, or from
  ``base = "stock:FILE.mtn"``).

The stock Type A page map (fact sheet section 11, checked page by page in the stock
``BIO_PRM_HumanoidTypeA_en.mtn``): blocks of 12 pages from 32; in each, start / middle /
end pages for the left and the right foot, every even page chained to the odd page
after it; the middle four pages are the loop.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from evogait.errors import InputError
from evogait.gait import BUILTIN_GAITS, Gait, GaitFileError, load_gait
from evogait.userfile import load_toml

ROLES = ("forward", "backward", "turn-left", "turn-right", "side-left", "side-right")
"""The steering roles, in the order of the stock walking blocks."""
READY_PAGE = 31
"""The stock Type A walk-ready page."""
BLOCK_PAGES = 12
"""Pages in one stock walking block."""


@dataclass(frozen=True)
class Block:
    """One stock walking block: its 12 pages from ``first`` and its loop pages."""

    role: str
    first: int

    @property
    def last(self) -> int:
        return self.first + BLOCK_PAGES - 1

    @property
    def loop(self) -> tuple[int, int]:
        """(first, last) page of the loop: the block's middle four pages."""
        return self.first + 4, self.first + 7


STOCK_BLOCKS: dict[str, Block] = {
    role: Block(role, 32 + BLOCK_PAGES * k) for k, role in enumerate(ROLES)
}
"""Role -> its stock Type A block: forward 32-43 (loop 36-39), backward 44-55 (48-51),
turn left 56-67 (60-63), turn right 68-79 (72-75), sidestep left 80-91 (84-87),
sidestep right 92-103 (96-99)."""
BUILTIN_ROLES: dict[str, str] = {
    "forward": "fast",
    "backward": "backward",
    "turn-left": "turn-left",
    "turn-right": "turn-right",
    "side-left": "side-left",
    "side-right": "side-right",
}
"""Role -> the built-in gait that plays it in ``builtin_set``."""
MAX_SET_BYTES = 64 * 1024


@dataclass(frozen=True, eq=False)
class GaitSet(Mapping[str, Gait]):
    """Role -> gait for every one of ``ROLES``; ``sources`` says where each came from,
    ``files`` which files it was read from (a command's inputs, never its outputs)."""

    gaits: Mapping[str, Gait]
    sources: Mapping[str, str]
    name: str = "set"
    files: tuple[Path, ...] = ()

    def __post_init__(self) -> None:
        missing = [r for r in ROLES if r not in self.gaits]
        extra = [r for r in self.gaits if r not in ROLES]
        if missing or extra:
            raise InputError(
                f"{self.name}: a steering set needs exactly the roles {', '.join(ROLES)}"
                + (f"; missing {', '.join(missing)}" if missing else "")
                + (f"; unknown {', '.join(map(repr, extra))}" if extra else "")
            )
        robots = {g.spec.name for g in self.gaits.values()}
        if len(robots) > 1:
            raise InputError(f"{self.name}: its gaits are for different robots {sorted(robots)}")

    def __getitem__(self, role: str) -> Gait:
        return self.gaits[role]

    def __iter__(self) -> Iterator[str]:
        return iter(ROLES)

    def __len__(self) -> int:
        return len(ROLES)

    @property
    def spec(self):
        """The robot of the set's gaits."""
        return self.gaits[ROLES[0]].spec


def builtin_set() -> GaitSet:
    """evogait's steering set: ``fast`` forward and the steering built-ins."""
    return GaitSet(
        {role: load_gait(name) for role, name in BUILTIN_ROLES.items()},
        {role: f"built-in {name}" for role, name in BUILTIN_ROLES.items()},
        name="builtin",
    )


def stock_set(path: str | os.PathLike[str]) -> GaitSet:
    """The loop pages of a stock Type A motion file (``STOCK_BLOCKS``), each imported as
    ``evogait import FILE --pages A-B`` does (default calibration, linear, the
    keyframes as the time grid, the pages' compliance)."""
    from evogait.motionfile.read import read_motion
    from evogait.motionfile.to_gait import motion_to_gait
    from evogait.transfer.calibration import load_calibration

    motion = read_motion(path)
    calibration = load_calibration(None)
    gaits = {}
    for role, block in STOCK_BLOCKS.items():
        first, last = block.loop
        if last > len(motion.pages):
            raise InputError(
                f"{path}: has {len(motion.pages)} pages, so no {role} loop {first}-{last}"
                " (the stock Type A page map)"
            )
        gaits[role] = motion_to_gait(motion, first, last, calibration)
    sources = {
        role: f"{Path(path).name} pages {b.loop[0]}-{b.loop[1]}" for role, b in STOCK_BLOCKS.items()
    }
    return GaitSet(gaits, sources, name=f"stock:{Path(path).name}", files=(Path(path),))


def load_set(spec: str | os.PathLike[str]) -> GaitSet:
    """``builtin``, ``stock:FILE.mtn`` or a set TOML file (module docstring)."""
    text = str(spec)
    if text == "builtin":
        return builtin_set()
    if text.startswith("stock:"):
        return stock_set(text[len("stock:") :])
    path = Path(text)
    if not path.exists():  # anything else there: the bounded reader says what it is
        raise InputError(f"{text}: no such steering set (builtin, stock:FILE.mtn or a .toml)")
    doc = load_toml(  # the one bounded reader: regular file, size, depth, UTF-8, numbers
        path, "set file", MAX_SET_BYTES, InputError, syntax="not a readable TOML set file ({error})"
    )
    unknown = set(doc) - {"base", "gaits"}
    if unknown:
        raise InputError(f"{text}: unknown keys {sorted(unknown)} (base, gaits)")
    base_spec = doc.get("base", "builtin")
    if not isinstance(base_spec, str) or not (
        base_spec == "builtin" or base_spec.startswith("stock:")
    ):
        raise InputError(f"{text}: base must be 'builtin' or 'stock:FILE.mtn'")
    if base_spec.startswith("stock:"):
        mtn = Path(base_spec[len("stock:") :])
        base = stock_set(mtn if mtn.is_absolute() else path.parent / mtn)
    else:
        base = builtin_set()
    table = doc.get("gaits", {})
    if not isinstance(table, dict):
        raise InputError(f"{text}: [gaits] must be a table of role = gait")
    gaits, sources = dict(base.gaits), dict(base.sources)
    files = [path, *base.files]
    for role, gspec in table.items():
        if role not in ROLES:
            raise InputError(f"{text}: unknown role {role!r} in [gaits] ({', '.join(ROLES)})")
        if not isinstance(gspec, str):
            raise InputError(f"{text}: [gaits] {role} must be a gait name or file")
        ref = gspec if gspec in BUILTIN_GAITS else str(path.parent / gspec)
        try:
            gaits[role] = load_gait(ref)
        except GaitFileError as err:
            raise InputError(f"{text}: [gaits] {role}: {err}") from None
        sources[role] = gspec
        if gspec not in BUILTIN_GAITS:
            files.append(Path(ref))
    return GaitSet(gaits, sources, name=path.name, files=tuple(files))
