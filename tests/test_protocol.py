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
from pipeline.protocol.shaping import SIDES, gap_widths, landmarks, plan_shaping, spherical_aggregate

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
    assert C["donors.cells_per_heart_field"] == 2500
    assert "Not stated in the thesis" in C.cite("donors.cells_per_heart_field")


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
    d = b.donors
    assert d.method == "stacked"
    # stacked: the thesis's 2 caps + 1 heart field unless more cells are needed
    epi = round((plan.shaping.aggregate.volume_um3 - 8 * vv) * per_voxel / vv)
    assert d.epidermis_cells == epi and d.cardiac_cells == b.contractile_cells
    assert d.caps_per_organism == max(2, math.ceil(epi / 2000))
    assert d.heart_fields_per_organism == math.ceil(b.contractile_cells / 2500)
    # batch of 6 organisms (S9.1) with the 50 % margin, rounded up
    assert d.caps_total == math.ceil(d.caps_per_organism * 6 * 1.5)
    assert d.cardiac_donor_embryos == 9 and d.epidermis_donor_embryos == d.caps_total


def _budget_of(body, method="stacked"):
    from pipeline.protocol.plan import MethodChoice, budget_rows
    plan = make_plan(make_design(body, id="b"), C, method=MethodChoice(method))
    return plan, {r[0]: r for r in budget_rows(plan)}


@pytest.mark.parametrize("method", ["stacked", "dissociated"])
@pytest.mark.parametrize("kind", ["all-passive", "all-contractile", "mixed"])
def test_material_budget_adds_up_from_the_tissue_volumes(kind, method):
    """Epidermis cells = (aggregate - contractile volume) x density, cardiac
    cells = contractile volume x density; caps and heart fields follow from
    each with its own basis (Fig. S18, 7.4)."""
    body = np.ones((6, 6, 4), np.int8)
    if kind == "all-contractile":
        body[:] = 2
    elif kind == "mixed":
        body[1:5, 1:5, 1:3] = 2
    plan, rows = _budget_of(body, method)
    b, d = plan.budget, plan.budget.donors
    rho = b.cells_per_um3
    v_c = (body == 2).sum() * plan.scale.voxel_volume_um3
    assert d.method == method
    assert d.cardiac_cells == round(v_c * rho)
    assert d.epidermis_cells == round((plan.shaping.aggregate.volume_um3 - v_c) * rho)
    caps = math.ceil(d.epidermis_cells / 2000)
    assert d.caps_per_organism == (max(2, caps) if method == "stacked" else caps)
    assert d.heart_fields_per_organism == math.ceil(d.cardiac_cells / 2500)
    assert d.heart_fields_total == math.ceil(d.heart_fields_per_organism * 6 * 1.5)
    if kind == "all-passive":
        assert d.cardiac_cells == 0 and d.heart_fields_per_organism == 0 and d.cardiac_donor_embryos == 0
        assert "no contractile tissue" in rows["heart fields per organism"][3]
    if kind == "all-contractile":        # the epidermis is only the tissue that shaping removes
        assert d.epidermis_cells == b.removed_cells + (b.body_cells - b.contractile_cells)
        assert d.heart_fields_per_organism > 1
    # every row its own basis: caps from epidermis cells, heart fields from cardiac cells
    caps_b, hf_b = rows["animal caps per organism"][3], rows["heart fields per organism"][3]
    assert caps_b != hf_b
    assert f"{d.epidermis_cells} epidermis cells" in caps_b
    if d.cardiac_cells:
        assert f"{d.cardiac_cells} cardiac cells / 2500 cells per heart field" in hf_b
    bases = [r[3] for r in rows.values()]
    assert len(bases) == len(set(bases)), "two budget rows share a basis"
    assert rows["epidermis-donor embryos to inject (Notch ICD + GFPIII)"][1] == str(d.caps_total)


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
    assert all(r["heal_after_h"] == "" for r in rows)             # cells re-aggregate instead (schedule)
    stacked = [r for r in layer_rows(plan) if r["method"] == "stacked"]
    # the stack heals once, after its last layer (7.4: "the three layers were allowed to heal for one hour")
    assert [r["heal_after_h"] for r in stacked] == [""] * (len(stacked) - 1) + ["1"]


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
    # trims first (dorsal, lateral, ventral), then features outside-in, large
    # first, enclosed voids last
    stages = [c.stage for c in plan.cuts]
    assert stages == sorted(stages, key=["trim", "feature", "enclosed"].index)
    trims = [c.approach for c in plan.cuts if c.stage == "trim"]
    order = [n for n, *_ in SIDES]
    assert trims == sorted(trims, key=order.index)
    keys = [(c.min_depth_cells, -c.cells) for c in plan.cuts if c.stage == "feature"]
    assert keys == sorted(keys)


def _random_designs(n=6, seed=11):
    from pipeline.lattice import largest_component
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        b = (rng.random((6, 5, 5)) < 0.7).astype(np.int8)
        b[rng.random(b.shape) < 0.3] *= 2
        out.append(np.where(largest_component(b > 0), b, 0).astype(np.int8))
    return out


CUT_CASES = [(name, SHAPES[name]) for name in sorted(SHAPES)] + [
    (f"random{i}", b) for i, b in enumerate(_random_designs())]


@pytest.mark.parametrize("k", [1, 2])
@pytest.mark.parametrize("name,body", CUT_CASES, ids=[n for n, _ in CUT_CASES])
def test_a_cut_never_removes_tissue_the_design_keeps(name, body, k):
    """Done in order, as written (trim planes relative to the centre, feature
    regions from their approach side), the cuts leave exactly the design
    (and any enclosed void, which is left alone)."""
    plan = plan_shaping(body, 100.0, upsample_k=k)
    agg = plan.aggregate
    cell, centre = agg.cell_um, agg.centre
    grid = np.indices(agg.mask.shape).astype(float)
    tissue = agg.mask.copy()
    for c in plan.cuts:
        assert not (c.mask & agg.design).any(), f"cut {c.number} removes design tissue"
        assert (c.mask <= tissue).all(), f"cut {c.number} removes tissue already gone"
        if c.stage == "trim":
            # the plane as printed: every design cell on the kept side, every cut cell beyond it
            lo_um = (grid[c.axis] - centre[c.axis]) * cell          # lower face of each cell
            hi_um = lo_um + cell
            if c.sign > 0:
                assert (hi_um[agg.design] <= c.plane_um + 1e-9).all()
                assert (lo_um[c.mask] >= c.plane_um - 1e-9).all()
            else:
                assert (lo_um[agg.design] >= c.plane_um - 1e-9).all()
                assert (hi_um[c.mask] <= c.plane_um + 1e-9).all()
            # and it takes everything still there beyond the plane
            beyond = (lo_um >= c.plane_um - 1e-9) if c.sign > 0 else (hi_um <= c.plane_um + 1e-9)
            assert np.array_equal(c.mask, tissue & beyond)
        elif c.stage == "feature":
            # the way in from the approach side crosses no design tissue
            d = np.moveaxis(agg.design, c.axis, 0)
            blocked = (np.flip(np.cumsum(np.flip(d, 0), 0), 0) - d if c.sign > 0 else np.cumsum(d, 0) - d) > 0
            assert not np.moveaxis(blocked, 0, c.axis)[c.mask].any(), f"cut {c.number} path crosses the design"
        if c.stage != "enclosed":                  # a void cannot be carved: it stays
            tissue &= ~c.mask
    enclosed = np.zeros_like(tissue)
    for c in plan.cuts:
        if c.stage == "enclosed":
            enclosed |= c.mask
    assert np.array_equal(tissue, agg.design | enclosed), "after the cuts, more (or less) than the design is left"


def test_trims_are_symmetric_about_the_centre_for_a_box():
    plan = plan_shaping(np.ones((8, 6, 4), np.int8), 100.0)
    planes = {c.approach: c.plane_um for c in plan.cuts if c.stage == "trim"}
    assert planes["lateral +x"] == -planes["lateral -x"] == 400.0
    assert planes["lateral +y"] == -planes["lateral -y"] == 300.0
    assert planes["dorsal (+z)"] == -planes["ventral (-z)"] == 200.0
    assert all(c.tool == "cautery" for c in plan.cuts)


def test_landmarks_cardiac_patch_fixes_the_axis_or_a_nick_marks_it():
    b = np.ones((8, 8, 4), np.int8)
    b[5:7, 3:5, 1:3] = 2                         # patch 2 voxels toward +x of the centre
    lm = landmarks(plan_shaping(b, 100.0), 100.0)
    assert lm.axis_from_patch and lm.cardiac_angle_deg == pytest.approx(0.0)
    assert lm.cardiac_centroid_um[:2] == pytest.approx((200.0, 0.0))
    from pipeline.protocol.surgery import landmark_lines
    assert "+x points along that line" in " ".join(landmark_lines(lm))
    b2 = np.ones((8, 8, 4), np.int8)
    b2[3:5, 5:7, 1:3] = 2                        # patch toward +y: +x is 90° clockwise from it
    lm2 = landmarks(plan_shaping(b2, 100.0), 100.0)
    assert lm2.cardiac_angle_deg == pytest.approx(90.0)
    assert "+x points 90° clockwise from that line" in " ".join(landmark_lines(lm2))
    b = np.ones((8, 8, 4), np.int8)
    b[3:5, 3:5, 1:3] = 2                         # centred patch: choose +x and nick it
    plan = plan_shaping(b, 100.0)
    lm = landmarks(plan, 100.0)
    assert not lm.axis_from_patch and lm.cardiac_angle_deg is None and lm.nick_cut is not None
    cut = plan.cuts[lm.nick_cut - 1]
    idx = tuple(int(v) for v in np.floor(np.array(lm.nick_um) / plan.aggregate.cell_um + plan.aggregate.centre))
    assert cut.mask[idx], "the +x nick lies in tissue its cut removes"
    assert lm.nick_um[0] > 0 and abs(lm.nick_um[1]) <= 100.0


def test_each_cut_names_its_tool_and_the_setting_from_the_lab_constants(tmp_path):
    from pipeline.protocol.surgery import cut_instruction
    plan = plan_shaping(SHAPES["slot"], 100.0)
    trim = next(c for c in plan.cuts if c.stage == "trim")
    feat = next(c for c in plan.cuts if c.stage == "feature")
    assert "MC-2010" in cut_instruction(trim, C) and "not given in the thesis" in cut_instruction(trim, C)
    assert "Dumont 11241-30 #4" in cut_instruction(feat, C) and "sharpened" in cut_instruction(feat, C)
    d = tmp_path / "p"
    shutil.copytree(C.directory, d, ignore=shutil.ignore_patterns("*.md"))
    doc = yaml.safe_load((d / "lab_constants.yaml").read_text())
    doc["shaping"]["cautery_setting"]["value"] = "output 3, foot pedal pulses"
    (d / "lab_constants.yaml").write_text(yaml.safe_dump(doc, allow_unicode=True))
    assert "setting: output 3, foot pedal pulses" in cut_instruction(trim, load_constants(d))
    doc["shaping"]["cautery_tool"]["value"] = 3
    (d / "lab_constants.yaml").write_text(yaml.safe_dump(doc, allow_unicode=True))
    with pytest.raises(ProtocolConfigError, match="shaping.cautery_tool.*must be text"):
        load_constants(d)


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
    assert [(c.stage, c.side, c.cells) for c in plan.cuts] == [("trim", "dorsal", 5), ("trim", "ventral", 5)]
    top, bottom = plan.cuts
    # positions are µm from the aggregate centre (the plate's middle)
    assert top.min_um == (-15.0, -15.0, 5.0) and top.max_um == (15.0, 15.0, 15.0)
    assert top.centroid_um == pytest.approx((0.0, 0.0, 10.0)) and top.plane_um == 5.0
    assert bottom.min_um == (-15.0, -15.0, -15.0) and bottom.plane_um == -5.0 and bottom.depth_um == 10.0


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


# -- schedule ------------------------------------------------------------------
def test_schedule_order_and_temperatures_match_the_thesis():
    for method in ("stacked", "dissociated"):
        steps = {s.id: s for s in build_schedule(C, method)}
        order = [s.id for s in build_schedule(C, method)]
        assemble = "stack" if method == "stacked" else "place_cells"
        for a, b in [("inject", "animal_caps"), ("animal_caps", assemble), ("heart_fields", assemble),
                     (assemble, "culture"), ("culture", "shaping"), ("shaping", "raise"), ("raise", "imaging")]:
            assert order.index(a) < order.index(b), (method, a, b)
        assert steps["inject"].stage == "4-cell" and steps["inject"].start_h == 0
        # "Twenty four hours after injection"
        assert steps["animal_caps"].stage == "9-10" and steps["animal_caps"].start_h == 24
        assert steps["heart_fields"].stage == "23-24"
        assert steps["rear_epidermis_donors"].temperature_C == 14      # Notch ICD embryos at 14 °C
        assert steps["rear_cardiac_donors"].temperature_C == 22        # tdTomato embryos at 22 °C
        assert steps["shaping"].duration_h == 3 and steps["shaping"].day == 3
        assert steps["culture"].temperature_C == 14 and steps["raise"].temperature_C == 14
        assert "gentamicin" in steps["culture"].medium and "0.75x MMR" in steps["culture"].medium
        assert steps["imaging"].temperature_C == 20
        assert "370 pg" in steps["inject"].instructions
    stacked = {s.id: s for s in build_schedule(C, "stacked")}
    assert stacked["heal"].duration_h == 1 and stacked["heal"].temperature_C == 22    # 7.4, three layers
    diss = {s.id: s for s in build_schedule(C, "dissociated")}
    assert diss["reaggregate"].duration_h == 24 and diss["reaggregate"].temperature_C == 14
    assert diss["shaping"].start_h - diss["reaggregate"].start_h == 48                 # 48 h after re-aggregation


def test_each_build_method_has_its_own_timeline():
    """One method, one timeline (S8.2): the stacked protocol never re-aggregates
    a sphere and the dissociated one never stacks caps; a step shared by both
    ('both') is the same step, at the same time, in both."""
    st, di = build_schedule(C, "stacked"), build_schedule(C, "dissociated")
    ids_st, ids_di = {s.id for s in st}, {s.id for s in di}
    assert {"stack", "heal"} <= ids_st and not {"dissociate", "place_cells", "reaggregate"} & ids_st
    assert {"dissociate", "place_cells", "reaggregate"} <= ids_di and not {"stack", "heal"} & ids_di
    assert {s.method for s in st} == {"both", "stacked"} and {s.method for s in di} == {"both", "dissociated"}
    for s in st:
        if s.method == "both":
            (t,) = [x for x in di if x.id == s.id]
            assert (t.start_h, t.duration_h, t.temperature_C, t.medium, t.instructions) == (
                s.start_h, s.duration_h, s.temperature_C, s.medium, s.instructions), s.id
    # where the methods differ, each has its own variant of the step, marked with its method
    for sid in ("culture", "shaping"):
        a, b = (next(x for x in sch if x.id == sid) for sch in (st, di))
        assert (a.method, b.method) == ("stacked", "dissociated") and a.source != b.source
    # the plan follows the chosen method only
    from pipeline.protocol.plan import MethodChoice, schedule_rows
    for m in ("stacked", "dissociated"):
        rows = schedule_rows(make_plan(make_design(sandwich(), id="s"), C, method=MethodChoice(m)))
        assert {r["method"] for r in rows} == {"both", m}


def test_schedule_temperature_is_a_number_or_empty():
    for m in ("stacked", "dissociated"):
        for s in build_schedule(C, m):
            assert s.temperature_C is None or isinstance(s.temperature_C, float), s.id
    from pipeline.protocol.plan import MethodChoice, schedule_rows
    for r in schedule_rows(make_plan(make_design(sandwich(), id="s"), C, method=MethodChoice("stacked"))):
        assert r["temperature_C"] == "" or float(r["temperature_C"]) == float(r["temperature_C"]), r
        assert "notes" in r


def _edited_schedule(tmp_path, edit):
    d = tmp_path / "p"
    shutil.copytree(C.directory, d, ignore=shutil.ignore_patterns("*.md"))
    doc = yaml.safe_load((d / "schedule.yaml").read_text())
    edit(doc)
    (d / "schedule.yaml").write_text(yaml.safe_dump(doc, allow_unicode=True))
    return d


def test_text_in_the_temperature_column_is_rejected(tmp_path):
    def edit(doc):
        next(s for s in doc["steps"] if s["id"] == "rear_cardiac_donors")["temperature_C"] = "tdTomato 22; Notch ICD 14"
    with pytest.raises(ProtocolConfigError, match=r"schedule.yaml: field 'steps\[2\].temperature_C'.*number"):
        load_constants(_edited_schedule(tmp_path, edit))


def test_a_shared_step_that_differs_between_methods_is_rejected(tmp_path):
    """Moving the stacked shaping by an hour moves 'raise' in one method only:
    then 'raise' is not one step of both methods."""
    def edit(doc):
        next(s for s in doc["steps"] if s["id"] == "shaping" and s["method"] == "stacked")["offset_h"] = 49
    with pytest.raises(ProtocolConfigError, match=r"\(raise\).*starts at 76 h in the stacked and 75 h"):
        load_constants(_edited_schedule(tmp_path, edit))


# -- injections and imaging channels (7.4, S9.1) -------------------------------
def test_every_imaging_channel_has_an_injected_reporter():
    """The imaging plan's FITC (GFPIII, epidermis) and TRITC (tdTomato, cardiac)
    channels (S9.1) each need their reporter injected into the donors of their
    tissue, named in the day-0 instructions and listed among the reagents."""
    channels = C.img("channels")
    assert {v["reporter"] for v in channels.values()} == {"GFPIII", "tdTomato"}
    inject = next(s for s in build_schedule(C, "stacked") if s.id == "inject")
    reagents = " ".join(r["item"] for r in C.reagents if r["category"] == "biological")
    for name, spec in channels.items():
        cohorts = [co for co in C.injections if co["tissue"] == spec["tissue"]]
        assert any(m["name"] == spec["reporter"] for co in cohorts for m in co["mrnas"]), name
        assert spec["reporter"] in inject.instructions and spec["reporter"] in reagents
    # and the cilia suppressor still goes into the epidermis (S8.1)
    epi = next(co for co in C.injections if co["tissue"] == "passive")
    assert [m["name"] for m in epi["mrnas"]] == ["Notch ICD", "GFPIII"]


def test_a_channel_without_an_injected_reporter_is_an_error(tmp_path):
    def edit(doc):
        doc["injections"][0]["mrnas"] = [m for m in doc["injections"][0]["mrnas"] if m["name"] != "GFPIII"]
    with pytest.raises(ProtocolConfigError, match=r"imaging.yaml: field 'channels.FITC.reporter'.*'GFPIII'"):
        load_constants(_edited_schedule(tmp_path, edit))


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
