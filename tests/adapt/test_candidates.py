"""The candidate-set format: what `adapt` writes, `trials` reads, and refusals."""

from __future__ import annotations

import json

import pytest

from evogait.adapt.candidates import (
    INDEX,
    Candidate,
    CandidatesError,
    read_candidates,
    write_candidates,
)
from evogait.gait import load_gait


def _set(tmp_path, n=3):
    fast = load_gait("fast")
    cands = [
        Candidate(f"g{i}", fast.with_period(fast.period_s * (1 + 0.1 * i)), 0.1 + 0.01 * i,
                  0.005, (0.1 + 0.01 * i, 0.001 * i, -0.5 * i))
        for i in range(n)
    ]  # fmt: skip
    return write_candidates(tmp_path / "c", cands, "bioloid-a", {"by": "test"}), cands


def test_round_trip(tmp_path):
    folder, cands = _set(tmp_path)
    got = read_candidates(folder)
    assert got.robot == "bioloid-a" and got.made_by == {"by": "test"}
    assert [c.name for c in got.candidates] == [c.name for c in cands]
    for a, b in zip(got.candidates, cands, strict=True):
        assert a.gait == b.gait
        assert (a.sim_speed_m_s, a.sim_speed_sd_m_s, a.descriptor) == (
            b.sim_speed_m_s, b.sim_speed_sd_m_s, b.descriptor)  # fmt: skip
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [INDEX, "c00.json", "c01.json", "c02.json"]
    )


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(format="other"), "format: must be 'evogait-candidates'"),
        (lambda d: d.update(candidates=[]), "candidates: must list 1..100 gaits"),
        (lambda d: d["candidates"][0].update(file="../x.json"), "file: must be a .json file"),
        (lambda d: d["candidates"][1].update(sim_speed_m_s=float("nan")), "must be a finite"),
        (lambda d: d["candidates"][1].update(descriptor=[1.0]), "descriptor: 1 numbers"),
        (lambda d: d["candidates"][0].update(sim_speed_sd_m_s=-1.0), "must be >= 0"),
    ],
)
def test_a_bad_index_is_refused_in_one_line(tmp_path, edit, message):
    folder, _ = _set(tmp_path)
    doc = json.loads((folder / INDEX).read_text())
    edit(doc)
    (folder / INDEX).write_text(json.dumps(doc))
    with pytest.raises(CandidatesError, match=message) as info:
        read_candidates(folder)
    assert "\n" not in str(info.value)


def test_not_a_set_and_an_empty_set_are_refused(tmp_path):
    with pytest.raises(CandidatesError, match="not a candidate set"):
        read_candidates(tmp_path)
    with pytest.raises(CandidatesError, match="holds 1..100"):
        write_candidates(tmp_path / "none", [], "bioloid-a", {})
    assert not (tmp_path / "none").exists()
