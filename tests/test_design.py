"""Design file format xenoloop.design/1: validating loader (docs/architecture.md)."""

import json

import numpy as np
import pytest

from pipeline.design import DesignError, load_design, make_design


def _doc(body, phase=None, **kw):
    b = np.asarray(body)
    d = {"format": "xenoloop.design/1", "id": "t", "body": b.tolist(),
         "phase": (np.zeros(b.shape) if phase is None else np.asarray(phase)).tolist(),
         "provenance": {}}
    d.update(kw)
    return d


def _write(tmp_path, doc, name="d.design.json"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def test_roundtrip(tmp_path):
    body = np.zeros((3, 2, 2), int)
    body[:, 0, 0] = [1, 2, 1]
    ph = np.random.default_rng(0).uniform(-1, 1, body.shape)
    d = make_design(body, ph, id="x", provenance={"run": 3})
    p = d.save(tmp_path / "x.design.json")
    e = load_design(p)
    assert e.id == "x" and e.provenance == {"run": 3}
    np.testing.assert_array_equal(e.body, body)
    np.testing.assert_array_equal(e.phase, ph)  # lossless float round trip
    assert (e.n_voxels, e.n_passive, e.n_contractile) == (3, 2, 1)


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d.pop("body"), "body"),
    (lambda d: d.pop("phase"), "phase"),
    (lambda d: d.pop("id"), "id"),
    (lambda d: d.pop("format"), "format"),
    (lambda d: d.update(format="other/1"), "format"),
    (lambda d: d["body"][0][0].__setitem__(0, 3), "body"),
    (lambda d: d["body"][0][0].__setitem__(0, "a"), "body"),
    (lambda d: d["body"][0].append([1, 1]), "body"),          # ragged
    (lambda d: d["phase"][0][0].__setitem__(0, float("nan")), "phase"),
    (lambda d: d.update(phase=[[[0.0]]]), "phase"),            # shape mismatch
    (lambda d: d.update(fixed=[[9, 0, 0]]), "fixed[0]"),
    (lambda d: d.update(provenance=3), "provenance"),
])
def test_bad_fields_name_file_and_field(tmp_path, mutate, field):
    doc = _doc(np.ones((2, 2, 2), int))
    mutate(doc)
    p = _write(tmp_path, json.dumps(doc, allow_nan=True))
    with pytest.raises(DesignError) as ei:
        load_design(p)
    assert ei.value.field == field
    assert str(p) in str(ei.value) and f"'{field}'" in str(ei.value)


def test_empty_and_corrupt_files(tmp_path):
    for text, field in [("", "<file>"), ("{not json", "<json>"), ("[]", "<root>")]:
        p = _write(tmp_path, text)
        with pytest.raises(DesignError) as ei:
            load_design(p)
        assert ei.value.field == field
    with pytest.raises(DesignError, match="no voxels"):
        load_design(_write(tmp_path, _doc(np.zeros((2, 2, 2), int))))
    with pytest.raises(DesignError, match="no such file"):
        load_design(tmp_path / "missing.json")


def test_largest_component_kept_and_reported(tmp_path, caplog):
    body = np.zeros((5, 1, 1), int)
    body[0:3, 0, 0] = 1
    body[4, 0, 0] = 2          # separate, smaller piece
    d = load_design(_write(tmp_path, _doc(body)))
    assert d.n_voxels == 3 and d.dropped_voxels == 1
    assert d.provenance["dropped_voxels"] == 1
    assert "dropped 1 voxel" in caplog.text


def test_fixed_cells_and_extra_fields_preserved(tmp_path):
    doc = _doc(np.ones((3, 1, 1), int), fixed=[[0, 0, 0]], genome={"nodes": 3})
    d = load_design(_write(tmp_path, doc))
    assert d.fixed == [(0, 0, 0)] and d.extra == {"genome": {"nodes": 3}}
    out = d.save(tmp_path / "o.design.json")
    again = json.loads(out.read_text())
    assert again["fixed"] == [[0, 0, 0]] and again["genome"] == {"nodes": 3}


# -- only JSON numbers: no coercion of booleans or strings ------------------
@pytest.mark.parametrize("field,value,index,words", [
    ("body", True, "[1][0][1]", "true (a boolean)"),
    ("body", "1.0", "[1][0][1]", "'1.0' (a string)"),
    ("body", "2", "[1][0][1]", "'2' (a string)"),
    ("body", 1.0, "[1][0][1]", "allowed values are the integers"),
    ("body", 3, "[1][0][1]", "allowed values are the integers"),
    ("phase", "2", "[1][0][1]", "'2' (a string)"),
    ("phase", False, "[1][0][1]", "false (a boolean)"),
    ("phase", None, "[1][0][1]", "null"),
])
def test_cells_must_be_json_numbers(tmp_path, field, value, index, words):
    doc = _doc(np.ones((2, 2, 2), int))
    doc[field][1][0][1] = value
    p = _write(tmp_path, doc)
    with pytest.raises(DesignError) as ei:
        load_design(p)
    msg = str(ei.value)
    assert ei.value.field == field
    assert str(p) in msg and f"'{field}'" in msg and index in msg and words in msg


def test_integer_cells_and_numeric_phase_still_load(tmp_path):
    doc = _doc(np.array([[[1, 2], [0, 1]], [[2, 1], [1, 1]]]))
    doc["phase"][0][0][1] = 1      # an integer phase is a number too
    d = load_design(_write(tmp_path, doc))
    assert d.body.dtype == np.int8 and d.phase[0, 0, 1] == 1.0


# -- ids are file names: a safe character set, checked where designs load ---
@pytest.mark.parametrize("bad", ["../../x", "a/b", "..", ".hidden", "", " ", "a b", "x\n", "-x", "é", 7, None,
                                 "x" * 129])
def test_unsafe_ids_are_rejected_naming_the_file(tmp_path, bad):
    p = _write(tmp_path, _doc(np.ones((2, 2, 2), int), id=bad))
    with pytest.raises(DesignError) as ei:
        load_design(p)
    assert ei.value.field == "id" and str(p) in str(ei.value)


@pytest.mark.parametrize("good", ["c1-r052", "blob-example", "bar+1", "A.b_c-9", "x" * 128])
def test_safe_ids_load(tmp_path, good):
    assert load_design(_write(tmp_path, _doc(np.ones((2, 2, 2), int), id=good))).id == good


def test_make_design_validates_the_id_too():
    with pytest.raises(DesignError, match="not a safe id"):
        make_design(np.ones((2, 2, 2), int), id="../evil")


def test_non_utf8_design_file_is_a_named_error(tmp_path):
    p = tmp_path / "d.design.json"
    p.write_bytes(b'{"id": "\xff"}')
    with pytest.raises(DesignError, match="not UTF-8"):
        load_design(p)
