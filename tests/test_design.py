"""Design file format xenoloop.design/1: validating loader (DESIGN.md)."""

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
