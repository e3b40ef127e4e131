"""A candidate set: the gaits an adaptation offers for trials on the robot.

``evogait adapt`` writes one into ``OUT/candidates/``; ``evogait trials --candidates
DIR`` reads it. Layout:

    DIR/candidates.json   {"format": "evogait-candidates", "format_version": 1,
                           "robot": "bioloid-a", "made_by": {...},
                           "candidates": [{"name": "c00", "file": "c00.json",
                                           "sim_speed_m_s": 0.121,
                                           "sim_speed_sd_m_s": 0.008,
                                           "descriptor": [0.121, 0.002, -0.4]}, ...]}
    DIR/c00.json ...      gait files (``evogait.gait.file``)

``sim_speed_m_s`` is the candidate's simulated forward speed on the identified robot (the
prior mean of the trials' model), ``sim_speed_sd_m_s`` its spread over the simulated
trials, ``descriptor`` what the trials' model measures closeness by (the simulated
forward speed, lateral speed and turn rate: m/s, m/s, deg/s). Files are named by the
index, one gait per candidate, each read through the bounded reader.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from evogait.atomic import write_tree_atomic
from evogait.errors import InputError
from evogait.gait.base import Gait
from evogait.gait.file import gait_to_dict, load_gait_file
from evogait.userfile import load_document

FORMAT = "evogait-candidates"
FORMAT_VERSION = 1
INDEX = "candidates.json"
MAX_CANDIDATES = 100
MAX_INDEX_BYTES = 1_000_000
DESCRIPTOR = ("forward_speed_m_s", "lateral_speed_m_s", "turn_rate_deg_s")


class CandidatesError(InputError, ValueError):
    """A candidate set that cannot be used; one line naming the file and the field."""


@dataclass(frozen=True)
class Candidate:
    """One gait of the set, with what the simulation says of it."""

    name: str
    gait: Gait
    sim_speed_m_s: float
    sim_speed_sd_m_s: float
    descriptor: tuple[float, ...]
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CandidateSet:
    candidates: tuple[Candidate, ...]
    robot: str
    made_by: dict[str, Any]
    source: str


def _finite(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CandidatesError(f"{where}: must be a finite number, got {value!r:.40}")
    return float(value)


def write_candidates(
    out_dir: str | Path,
    candidates: Sequence[Candidate],
    robot: str,
    made_by: dict[str, Any],
    force: bool = False,
) -> Path:
    """Write the set as a whole tree (atomic: all files or none; ``force`` replaces a
    set of the same names)."""
    import json

    if not 1 <= len(candidates) <= MAX_CANDIDATES:
        raise CandidatesError(f"a candidate set holds 1..{MAX_CANDIDATES} gaits")
    files: dict[str, str] = {}
    entries = []
    for i, c in enumerate(candidates):
        name = f"c{i:02d}.json"
        files[name] = json.dumps(gait_to_dict(c.gait, name=c.name, meta=c.meta), indent=1) + "\n"
        entries.append(
            {
                "name": c.name,
                "file": name,
                "sim_speed_m_s": _finite(c.sim_speed_m_s, "sim_speed_m_s"),
                "sim_speed_sd_m_s": _finite(c.sim_speed_sd_m_s, "sim_speed_sd_m_s"),
                "descriptor": [_finite(x, "descriptor") for x in c.descriptor],
            }
        )
    index = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "robot": robot,
        "descriptor": list(DESCRIPTOR),
        "made_by": made_by,
        "candidates": entries,
    }
    files[INDEX] = json.dumps(index, indent=1) + "\n"
    return write_tree_atomic(Path(out_dir), files, force=force)


def read_candidates(path: str | Path) -> CandidateSet:
    """Read DIR/candidates.json and its gaits; CandidatesError (one line) if unusable."""
    folder = Path(path)
    index_path = folder / INDEX
    if not folder.is_dir() or not index_path.is_file():
        raise CandidatesError(
            f"{folder}: not a candidate set (no {INDEX}); `evogait adapt` writes one"
        )
    doc = load_document(index_path, "candidate set", MAX_INDEX_BYTES, CandidatesError)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CandidatesError(f"{index_path}: format: must be {FORMAT!r}")
    if doc.get("format_version") != FORMAT_VERSION:
        raise CandidatesError(f"{index_path}: format_version: must be {FORMAT_VERSION}")
    entries = doc.get("candidates")
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_CANDIDATES:
        raise CandidatesError(f"{index_path}: candidates: must list 1..{MAX_CANDIDATES} gaits")
    out = []
    dims = None
    for i, e in enumerate(entries):
        where = f"{index_path}: candidates[{i}]"
        if not isinstance(e, dict):
            raise CandidatesError(f"{where}: must be a table")
        file = e.get("file")
        if not isinstance(file, str) or Path(file).name != file or not file.endswith(".json"):
            raise CandidatesError(f"{where}.file: must be a .json file name in {folder}")
        desc = e.get("descriptor")
        if not isinstance(desc, list) or not 1 <= len(desc) <= 16:
            raise CandidatesError(f"{where}.descriptor: must be a list of 1..16 numbers")
        desc_t = tuple(_finite(x, f"{where}.descriptor") for x in desc)
        if dims is not None and len(desc_t) != dims:
            raise CandidatesError(f"{where}.descriptor: {len(desc_t)} numbers, the others {dims}")
        dims = len(desc_t)
        sd = _finite(e.get("sim_speed_sd_m_s"), f"{where}.sim_speed_sd_m_s")
        if sd < 0:
            raise CandidatesError(f"{where}.sim_speed_sd_m_s: must be >= 0, got {sd}")
        name = e.get("name", file.removesuffix(".json"))
        if not isinstance(name, str) or not 1 <= len(name) <= 200:
            raise CandidatesError(f"{where}.name: must be a string of 1..200 characters")
        gait = load_gait_file(folder / file)
        out.append(
            Candidate(
                name=name,
                gait=gait,
                sim_speed_m_s=_finite(e.get("sim_speed_m_s"), f"{where}.sim_speed_m_s"),
                sim_speed_sd_m_s=sd,
                descriptor=desc_t,
            )
        )
    robots = {c.gait.robot for c in out}
    if len(robots) != 1:
        raise CandidatesError(
            f"{index_path}: the gaits are of {len(robots)} robots; one set, one robot"
        )
    made_by = doc.get("made_by", {})
    return CandidateSet(
        tuple(out), robots.pop(), made_by if isinstance(made_by, dict) else {}, str(folder)
    )
