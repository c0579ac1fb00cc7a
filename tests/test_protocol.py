"""Realizability generator (thesis 7.4, S8, Fig. S6): plans on hand-made designs."""

import math
import shutil

import numpy as np
import pytest
import yaml

from pipeline.design import make_design
from pipeline.protocol import load_constants, make_plan
from pipeline.protocol.buildability import check_design, orient_for_layering, read_build_filter
from pipeline.protocol.constants import ProtocolConfigError
from pipeline.protocol.layering import CARDIAC, EPIDERMIS, MIXED, map_text, stacked_bands
from pipeline.protocol.scale import design_scale
from pipeline.protocol.schedule import build_schedule
from pipeline.protocol.shaping import gap_widths, plan_shaping, silhouette, spherical_aggregate

C = load_constants()


def sandwich():
    """4x4x5: ventral epidermis, 2 slices with a 2x2 cardiac core, 2 dorsal epidermis slices."""
    b = np.ones((4, 4, 5), np.int8)
    b[1:3, 1:3, 1:3] = 2
    return b


# -- constants ---------------------------------------------------------------
def test_every_constant_cites_the_thesis_or_says_it_is_not_there():
    for name, c in C.values.items():
        assert c.source, name
    # values quoted from the thesis
    assert C["cells.aggregate_cells"] == 10000 and C["cells.final_body_cells"] == 5000
    assert C["donors.animal_caps_pooled"] == 5 and C["build.well_diameter_um"] == 1000
    assert C["build.healing_time_h"] == 1 and C["build.healing_temperature_C"] == 22
    assert C["cells.cell_diameter_um"] == 30 and C["build.electrode_tip_um"] == 13
    assert C["donors.cells_per_heart_field"] is None
    assert "Not in the thesis" in C.cite("donors.cells_per_heart_field")


def test_bad_constant_names_file_and_field(tmp_path):
    d = tmp_path / "protocols"
    shutil.copytree(C.directory, d, ignore=shutil.ignore_patterns("*.md"))
    doc = yaml.safe_load((d / "lab_constants.yaml").read_text())
    doc["cells"]["packing_fraction"]["value"] = 2.0
    (d / "lab_constants.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ProtocolConfigError, match=r"lab_constants.yaml: field 'cells.packing_fraction'"):
        load_constants(d)
    doc["cells"]["packing_fraction"]["value"] = 0.64
    del doc["cells"]["cell_diameter_um"]["source"]
    (d / "lab_constants.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ProtocolConfigError, match="cell_diameter_um.*source"):
        load_constants(d)


def test_bad_schedule_reference_is_named(tmp_path):
    d = tmp_path / "p"
    shutil.copytree(C.directory, d, ignore=shutil.ignore_patterns("*.md"))
    doc = yaml.safe_load((d / "schedule.yaml").read_text())
    doc["steps"][3]["after"] = "nonexistent"
    (d / "schedule.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ProtocolConfigError, match=r"schedule.yaml: field 'steps\[3\].after'"):
        load_constants(d)


# -- scale and material budget -----------------------------------------------
def test_scale_volumes_and_cell_counts_follow_from_constants():
    c = C.with_overrides(**{"scale.body_length_um": 800.0})
    plan = make_plan(make_design(sandwich(), id="s"), c)
    sc, b = plan.scale, plan.budget
    assert sc.extent_vox == (4, 4, 5) and sc.longest_axis == 2
    assert sc.um_per_voxel == pytest.approx(160.0)            # 800 µm / 5 voxels
    vv = 160.0 ** 3
    assert b.body_volume_um3 == pytest.approx(80 * vv)
    assert (b.n_passive, b.n_contractile) == (72, 8)
    assert b.contractile_fraction == pytest.approx(0.1)
    per_voxel = 0.64 * vv / (math.pi / 6 * 30.0 ** 3)         # 185.43 cells
    assert b.cells_per_voxel == pytest.approx(per_voxel)
    assert b.body_cells == round(80 * per_voxel)
    assert b.contractile_cells == round(8 * per_voxel)
    assert b.aggregate_cells == round(plan.shaping.aggregate.mask.sum() * per_voxel)
    stacked, diss = b.donors
    # stacked: the thesis's 2 caps + 1 heart field unless more cells are needed
    caps_needed = math.ceil((b.aggregate_cells - b.contractile_cells) / 2000)
    assert stacked.caps_per_organism == max(2, caps_needed)
    assert stacked.heart_fields_per_organism == 1
    assert diss.caps_per_organism == caps_needed
    # batch of 6 organisms (S9.1) with the 50 % margin, rounded up
    assert stacked.caps_total == math.ceil(stacked.caps_per_organism * 6 * 1.5)
    assert stacked.tdtomato_embryos == 9


def test_thesis_scale_packing_reproduces_10000_cells_in_a_750um_sphere():
    """The packing constant is derived so that 10,000 cells of 30 µm fill a
    750 µm sphere (Fig. S18, Video S2)."""
    from pipeline.protocol.scale import cells_in
    assert cells_in(math.pi / 6 * 750.0 ** 3, C) == pytest.approx(10000, rel=0.01)


def test_longest_axis_sets_the_scale():
    b = np.ones((8, 3, 2), np.int8)
    assert design_scale(b, 750.0).um_per_voxel == pytest.approx(93.75)


# -- layering ------------------------------------------------------------------
def test_stacked_bands_match_design_bottom_to_top():
    bands = stacked_bands(sandwich(), 100.0)
    assert [(b.z_first, b.z_last, b.tissue) for b in bands] == [(0, 0, EPIDERMIS), (1, 2, MIXED), (3, 4, EPIDERMIS)]
    assert [b.thickness_vox for b in bands] == [1, 2, 2]
    assert [b.thickness_um for b in bands] == [100.0, 200.0, 200.0]
    mid = bands[1]
    assert mid.cardiac_min_um == (100.0, 100.0, 100.0) and mid.cardiac_max_um == (300.0, 300.0, 300.0)
    assert mid.cardiac_centroid_um == pytest.approx((200.0, 200.0, 200.0))
    assert map_text(mid.map) == "PPPP/PCCP/PCCP/PPPP"
    assert bands[0].cardiac_min_um is None


def test_layer_bands_and_tissues_reconstruct_the_design():
    rng = np.random.default_rng(3)
    b = np.ones((5, 4, 7), np.int8)
    b[:, :, 2:5][rng.random((5, 4, 3)) < 0.4] = 2
    b[:, :, 5] = 2                                    # a pure cardiac slice
    b[0, 0, 6] = 0
    bands = stacked_bands(b, 50.0)
    z = 0
    for band in bands:
        assert band.z_first == z
        for zz in range(band.z_first, band.z_last + 1):
            s = b[:, :, zz]
            kinds = {(s == 1).any(), (s == 2).any()}
            expect = MIXED if kinds == {True} else (CARDIAC if (s == 2).any() else EPIDERMIS)
            assert band.tissue == expect
        z = band.z_last + 1
    assert z == b.shape[2]
    assert sum(x.passive_voxels for x in bands) == (b == 1).sum()
    assert sum(x.contractile_voxels for x in bands) == (b == 2).sum()
    # neighbouring bands differ in tissue (maximal runs)
    assert all(a.tissue != c.tissue for a, c in zip(bands, bands[1:]))


def test_dissociated_slices_count_cells_per_slice():
    c = C.with_overrides(**{"scale.body_length_um": 800.0})
    plan = make_plan(make_design(sandwich(), id="s"), c)
    assert len(plan.slices) == 5
    per = plan.budget.cells_per_voxel
    assert [s.contractile_voxels for s in plan.slices] == [0, 4, 4, 0, 0]
    assert all(s.passive_voxels + s.contractile_voxels == 16 for s in plan.slices)
    from pipeline.protocol.plan import layer_rows
    rows = [r for r in layer_rows(plan) if r["method"] == "dissociated"]
    assert [r["contractile_cells_est"] for r in rows] == [0, round(4 * per), round(4 * per), 0, 0]
    assert rows[0]["heal_after_h"] == "1" and rows[-1]["heal_after_h"] == ""


# -- shaping -------------------------------------------------------------------
SHAPES = {
    "box": np.ones((8, 8, 7), np.int8),
    "sandwich": sandwich(),
    "slot": np.where(np.isin(np.arange(8)[:, None, None], [3]) & (np.arange(7)[None, None, :] >= 3), 0,
                     np.ones((8, 8, 7), np.int8)).astype(np.int8),
    "void": np.pad(np.ones((4, 4, 4), np.int8), 1, constant_values=1),
}
SHAPES["void"][2:4, 2:4, 2:4] = 0


@pytest.mark.parametrize("name", sorted(SHAPES))
@pytest.mark.parametrize("k", [1, 2])
def test_removal_regions_plus_design_equal_the_aggregate(name, k):
    body = SHAPES[name]
    plan = plan_shaping(body, 100.0, upsample_k=k)
    agg = plan.aggregate
    union = np.zeros(agg.mask.shape, bool)
    for c in plan.cuts:
        assert not (union & c.mask).any(), "cuts overlap"
        assert not (c.mask & agg.design).any(), "a cut removes design tissue"
        union |= c.mask
    assert np.array_equal(union | agg.design, agg.mask)
    # the design embedded in the aggregate is the (upsampled) design
    o = agg.offset
    n = np.array(body.shape) * k
    sub = agg.body[o[0]:o[0] + n[0], o[1]:o[1] + n[1], o[2]:o[2] + n[2]]
    assert np.array_equal(sub, body.repeat(k, 0).repeat(k, 1).repeat(k, 2))
    assert agg.body.sum() == sub.sum()
    # outside-in, large first (enclosed voids last)
    keys = [(c.side == "enclosed", c.min_depth_cells, -c.cells) for c in plan.cuts]
    assert keys == sorted(keys)


def test_aggregate_is_the_smallest_sphere_containing_the_design():
    body = np.ones((3, 3, 3), np.int8)
    agg = spherical_aggregate(body, 10.0)
    assert agg.radius_cells == pytest.approx(math.sqrt(3))     # corner cell centres
    assert agg.diameter_um == pytest.approx((2 * math.sqrt(3) + 1) * 10.0)
    assert agg.mask.sum() == 27                                # face neighbours lie at distance 2
    assert plan_shaping(body, 10.0).cuts == []
    # a 3x3x1 plate: R = sqrt(2); the plus-shaped caps above and below fit inside
    plate = np.ones((3, 3, 1), np.int8)
    plan = plan_shaping(plate, 10.0)
    assert plan.aggregate.mask.sum() == 9 + 5 + 5
    assert plan.aggregate.diameter_um == pytest.approx((2 * math.sqrt(2) + 1) * 10.0)
    assert [(c.side, c.cells) for c in plan.cuts] == [("dorsal", 5), ("ventral", 5)]
    top, bottom = plan.cuts
    assert top.min_um == (0.0, 0.0, 10.0) and top.max_um == (30.0, 30.0, 20.0)
    assert top.centroid_um == pytest.approx((15.0, 15.0, 15.0))
    assert bottom.min_um == (0.0, 0.0, -10.0) and bottom.depth_um == 10.0


def test_concavity_warnings_against_the_100um_limit():
    slot1 = SHAPES["slot"]
    plan = plan_shaping(slot1, 93.75)           # 1-voxel slot = 94 µm < 100 µm
    w = [c for c in plan.cuts if c.concavity_um is not None]
    assert w and all(c.concavity_um == pytest.approx(93.75) for c in w)
    assert all("below the 100 µm stability limit" in c.warning for c in w)
    slot2 = np.ones((8, 8, 7), np.int8)
    slot2[3:5, :, 3:] = 0
    plan = plan_shaping(slot2, 93.75)           # 2 voxels = 187.5 µm: fine
    assert all(c.warning == "" for c in plan.cuts)
    assert min(c.concavity_um for c in plan.cuts if c.concavity_um) == pytest.approx(187.5)
    plan = plan_shaping(slot2, 62.5)            # 125 µm: within 1.5x of the limit
    assert any("near the 100 µm stability limit" in c.warning for c in plan.cuts)
    # an internal void cannot be carved
    plan = plan_shaping(SHAPES["void"], 100.0)
    assert plan.cuts[-1].side == "enclosed" and plan.cuts[-1].cells == 8


def test_gap_widths_on_a_notch():
    d = np.ones((5, 1, 3), bool)
    d[2, 0, 1:] = False
    g = gap_widths(d)
    assert g[2, 0, 1] == 1 and g[2, 0, 2] == 1 and np.isinf(g[0, 0, 0])


def test_silhouettes_have_view_shapes_and_highlight_cuts():
    plan = plan_shaping(SHAPES["slot"], 100.0)
    sx, sy, sz = plan.aggregate.mask.shape
    top, front, side = (silhouette(plan, v) for v in ("top", "front", "side"))
    assert top["aggregate"].shape == (sx, sy) and front["aggregate"].shape == (sx, sz)
    assert side["aggregate"].shape == (sy, sz)
    # looking from dorsal onto the slot we see the slot's cut (no design on top of it)
    assert (top["cut"] > 0).any() and (top["design"] > 0).any()
    assert set(np.unique(top["cut"])) <= {0} | {c.number for c in plan.cuts}


# -- schedule ------------------------------------------------------------------
def test_schedule_order_and_temperatures_match_the_thesis():
    steps = {s.id: s for s in build_schedule(C)}
    order = [s.id for s in build_schedule(C)]
    for a, b in [("inject", "animal_caps"), ("animal_caps", "heal"), ("heart_fields", "heal"),
                 ("heal", "aggregate"), ("aggregate", "culture"), ("culture", "shaping"),
                 ("shaping", "raise"), ("raise", "imaging")]:
        assert order.index(a) < order.index(b), (a, b)
    assert steps["inject"].stage == "4-cell" and steps["inject"].start_h == 0
    assert steps["animal_caps"].stage == "9-10" and steps["animal_caps"].start_h == 24   # "Twenty four hours after injection"
    assert steps["heart_fields"].stage == "23-24"
    assert steps["heal"].duration_h == 1 and steps["heal"].temperature_C == 22
    assert steps["aggregate"].duration_h == 24 and steps["aggregate"].temperature_C == 14
    assert steps["shaping"].start_h - steps["aggregate"].start_h == 48                  # 48 h after re-aggregation
    assert steps["shaping"].duration_h == 3
    assert steps["culture"].temperature_C == 14 and steps["raise"].temperature_C == 14
    assert "gentamicin" in steps["culture"].medium and "0.75x MMR" in steps["culture"].medium
    assert steps["imaging"].temperature_C == 20
    assert "370 pg" in steps["inject"].instructions
    assert steps["shaping"].day == 3


def test_reagents_quote_the_thesis_media():
    items = {r["item"]: r for r in C.reagents}
    diss = next(r for k, r in items.items() if k.startswith("Cell dissociation"))
    assert diss["composition"] == ("50.3 mM NaCl, 0.7 mM KCl, 9.2 mM Na2HPO4, 0.9 mM KH2PO4, "
                                   "2.4 mM NaHCO3, 1.0 mM EDTA, pH 7.3")
    stock = next(r for k, r in items.items() if "10x stock" in k)
    assert "20mM HEPES" in stock["composition"] and "pH 7.4" in stock["composition"]
    gent = items["Gentamicin"]
    assert gent["catalog"] == "15710072" and gent["amount"] == "5 µl per 10 ml 0.75x MMR"
    assert "not given in the thesis" in gent["composition"]
    cats = {r["category"] for r in C.reagents}
    assert {"medium", "biological", "tool", "imaging"} <= cats


# -- buildability --------------------------------------------------------------
def test_b1_rotation_found_when_bottom_layer_mixes():
    b = np.ones((3, 3, 4), np.int8)
    b[:, 0, :] = 2                              # cardiac wall on the -y side: z-layers all mix
    d = make_design(b, id="wall")
    assert not check_design(d).buildable
    oriented, R, how = orient_for_layering(d)
    assert R is not None and "rotated" in how
    v = check_design(oriented)
    assert "B1" not in v.failed
    plan = make_plan(d, C)
    assert plan.rotation is not None
    assert plan.bands[0].tissue != MIXED and plan.bands[-1].tissue != MIXED


def test_b1_and_b3_failures():
    b = np.ones((4, 4, 3), np.int8)
    b[:, :, 1] = 2                              # contractile middle: 2 passive regions
    v = check_design(make_design(b, id="split"))
    assert "B1" in v.failed and "2 separate face-connected regions" in " ".join(v.reasons)
    half = np.ones((2, 2, 2), np.int8)
    half[:, :, 1] = 2                           # exactly 50 % passive
    v = check_design(make_design(half, id="half"))
    assert v.failed == ["B3"] and v.stamp() == "not buildable: B3 failed"


def test_build_filter_csv_verdict(tmp_path):
    p = tmp_path / "build_filter.csv"
    p.write_text("id,run,rank,B1,B2,B3,failed,reason\n"
                 "c1-r001,1,1,pass,fail,pass,B2,1-voxel slot at x=3\nc1-r002,2,2,pass,pass,pass,,\n")
    v = read_build_filter(p, "c1-r001")
    assert v.failed == ["B2"] and "slot" in v.reasons[0]
    assert read_build_filter(p, "c1-r002").buildable
    assert read_build_filter(p, "nope") is None
    plan = make_plan(make_design(sandwich(), id="c1-r001"), C, build_filter_csv=p)
    assert plan.verdict.failed == ["B2"]
    with pytest.raises(ValueError, match="no such file"):
        read_build_filter(tmp_path / "missing.csv", "x")


def test_build_filter_orientation_is_kept():
    """A design from build_filter/selected carries extra.build and is used as oriented."""
    b = sandwich()
    d = make_design(b, id="sel")
    d.extra["build"] = {"rotation": np.eye(3, dtype=int).tolist(), "up": "+z"}
    plan = make_plan(d, C)
    assert plan.rotation is None and "build filter" in plan.orientation and "+z" in plan.orientation
    assert [x.tissue for x in plan.bands] == [EPIDERMIS, MIXED, EPIDERMIS]


def test_upsampled_plan_keeps_physical_positions():
    c1 = C.with_overrides(**{"scale.body_length_um": 800.0})
    c2 = C.with_overrides(**{"scale.body_length_um": 800.0, "build.upsample": 2})
    d = make_design(SHAPES["slot"], id="slot")
    p1, p2 = make_plan(d, c1), make_plan(d, c2)
    assert p2.shaping.aggregate.cell_um == pytest.approx(p1.shaping.aggregate.cell_um / 2)
    # same design volume, finer sphere: the aggregate diameters agree to within a voxel
    assert abs(p1.budget.aggregate_diameter_um - p2.budget.aggregate_diameter_um) < p1.scale.um_per_voxel
    assert p2.budget.body_cells == p1.budget.body_cells
    # the slot's concavity is the same in µm at both resolutions
    g1 = min(c.concavity_um for c in p1.shaping.cuts if c.concavity_um)
    g2 = min(c.concavity_um for c in p2.shaping.cuts if c.concavity_um)
    assert g1 == pytest.approx(g2) == pytest.approx(100.0)
