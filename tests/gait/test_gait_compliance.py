"""Per-servo compliance slopes carried by gaits: validation, every copy, gait files."""

from __future__ import annotations

import dataclasses
import json
import pickle
import re

import numpy as np
import pytest

from evogait.evolve.problem import TickMatrix
from evogait.evolve.tick_genome import gait_of, genome_of
from evogait.gait import (
    GAITS,
    GaitFileError,
    MatrixGait,
    PolynomialGait,
    gait_from_dict,
    gait_to_dict,
    load_gait_file,
    original_gait,
    save_gait,
)
from evogait.gait.base import COMPLIANCE_SLOPES

# The Robotis walk's levels (fact sheet section 7): 7 on the shoulders, 6 on the ankles.
WALK = {1: 128, 2: 128, 15: 64, 16: 64, 17: 64, 18: 64}


def walk_gait():
    return dataclasses.replace(original_gait(), compliance=WALK)


def test_slopes_are_the_ax12_steps_stored_read_only_and_sorted():
    gait = dataclasses.replace(original_gait(), compliance={18: 4, 1: 2, 9: 128})
    assert list(gait.compliance.items()) == [(1, 2), (9, 128), (18, 4)]
    with pytest.raises(TypeError):
        gait.compliance[1] = 4  # type: ignore[index]
    assert tuple(2**level for level in range(1, 8)) == COMPLIANCE_SLOPES
    assert original_gait().compliance is None
    assert dataclasses.replace(original_gait(), compliance={}).compliance is None


@pytest.mark.parametrize(
    ("compliance", "message"),
    [
        ({9: 33}, "compliance[9] is 33, not an AX-12 compliance slope"),
        ({9: 1}, "compliance[9] is 1, not an AX-12 compliance slope"),
        ({9: 256}, "compliance[9] is 256"),
        ({9: 32.0}, "compliance[9] must be an integer"),
        ({9: True}, "compliance[9] must be an integer"),
        ({19: 32}, "compliance: servo ID 19 is outside"),
        ({0: 32}, "compliance: servo ID 0 is outside"),
        ({"9": 32}, "compliance: servo ID must be an integer"),
        ([32] * 18, "compliance must be a mapping"),
        ({i: 32 for i in range(1, 40)}, "compliance names 39 servos"),
    ],
)
def test_bad_compliance_is_refused_in_one_line(compliance, message):
    with pytest.raises(ValueError, match=re.escape(message)) as info:
        dataclasses.replace(original_gait(), compliance=compliance)
    assert "\n" not in str(info.value)


def test_held_and_ready_pose_ids_may_carry_a_slope():
    gait = walk_gait()  # the original drives 9..18, holds 1..8: 1, 2 are held
    assert set(gait.hold) & set(gait.compliance) == {1, 2}
    ready = MatrixGait(table=[[512.0, 520.0]], motor_ids=(13,), compliance={1: 128})
    assert 1 not in ready.hold and ready.compliance == {1: 128}


def test_compliance_survives_every_copy_of_a_gait():
    gait = walk_gait()
    assert dataclasses.replace(gait, period_s=2.0).compliance == WALK
    assert gait.with_period(3.0).compliance == WALK
    assert gait.to_matrix(16).compliance == WALK
    assert gait.to_matrix(16).to_matrix(16).compliance == WALK
    assert gait.to_matrix(16).to_matrix(8).compliance == WALK
    assert gait.with_basis("x").compliance == WALK
    assert pickle.loads(pickle.dumps(gait)) == gait
    assert pickle.loads(pickle.dumps(gait)).compliance == WALK


@pytest.mark.parametrize("name", GAITS)
def test_every_representation_keeps_compliance(name):
    cls = GAITS[name]
    gait = cls.from_gait(walk_gait(), 64)
    assert gait.compliance == WALK
    assert (
        cls.from_params(
            gait.to_params(),
            gait.motor_ids,
            gait.units,
            gait.period_s,
            gait.hold,
            gait.robot,
            gait.compliance,
        )
        == gait
    )


def test_compliance_is_part_of_equality():
    plain, walk = original_gait(), walk_gait()
    assert plain != walk and hash(plain) != hash(walk)
    assert walk == dataclasses.replace(plain, compliance=dict(WALK))


def test_genome_decode_carries_the_template_compliance():
    template = walk_gait()
    genome = genome_of(template, 40)
    assert gait_of(genome, template).compliance == WALK
    decode = TickMatrix(template).decode
    assert pickle.loads(pickle.dumps(decode))(genome).compliance == WALK
    assert gait_of(genome, original_gait()).compliance is None


# ------------------------------------------------------------------ gait files
@pytest.mark.parametrize("name", GAITS)
def test_gait_file_round_trip_keeps_compliance(tmp_path, name):
    gait = GAITS[name].from_gait(walk_gait(), 64)
    path = save_gait(gait, tmp_path / "walk.json", meta={"note": "kept"})
    document = json.loads(path.read_text())
    assert document["meta"] == {
        "note": "kept",
        "compliance": {"1": 128, "2": 128, "15": 64, "16": 64, "17": 64, "18": 64},
    }
    loaded = load_gait_file(path)
    assert loaded == gait and loaded.compliance == WALK


def test_files_without_compliance_load_as_before(tmp_path):
    path = save_gait(original_gait(), tmp_path / "plain.json", meta={"compliance": {"9": 2}})
    document = json.loads(path.read_text())
    assert "compliance" not in document.get("meta", {})  # the gait's own slopes only
    assert load_gait_file(path).compliance is None
    document = gait_to_dict(original_gait())
    document["meta"] = {"compliance": None}
    assert gait_from_dict(document).compliance is None


@pytest.mark.parametrize(
    ("compliance", "message"),
    [
        ([128], "meta.compliance must be an object"),
        ({"x": 32}, "meta.compliance key 'x' is not a servo ID"),
        ({"9": "32"}, r"meta.compliance\[9\] must be an integer slope"),
        ({"9": 32.0}, r"meta.compliance\[9\] must be an integer slope"),
        ({"9": 32, "09": 64}, "names servo ID 9 twice"),
        ({"9": 48}, r"compliance\[9\] is 48, not an AX-12 compliance slope"),
        ({"40": 32}, "servo ID 40 is outside"),
    ],
)
def test_bad_meta_compliance_is_a_one_line_gait_file_error(tmp_path, compliance, message):
    document = gait_to_dict(PolynomialGait.from_gait(original_gait(), 64))
    document["meta"] = {"compliance": compliance}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(document))
    with pytest.raises(GaitFileError, match=message) as info:
        load_gait_file(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_saved_slopes_are_plain_json_integers(tmp_path):
    gait = MatrixGait(
        table=np.full((1, 4), 512.0), motor_ids=(13,), compliance={np.int64(13): np.int64(16)}
    )
    path = save_gait(gait, tmp_path / "numpy.json")
    assert json.loads(path.read_text())["meta"]["compliance"] == {"13": 16}
