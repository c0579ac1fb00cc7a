"""Scene-building and catalogue of the design viewer (pipeline.viewer).

Hand-made designs with hand-counted faces; synthetic trajectories with
known motion; a hand-made results directory with a broken design file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.design import CONTRACTILE, PASSIVE, make_design
from pipeline.viewer import scene as S
from pipeline.viewer.catalog import CatalogError, build_catalog
from pipeline.viewer.sample import VOXEL, synthetic_trajectory, write_sample_results

CYAN, RED = S.TISSUE_COLOURS[PASSIVE], S.TISSUE_COLOURS[CONTRACTILE]


def _design(body, phase=None, id="d"):
    return make_design(np.asarray(body, np.int8), phase, id=id)


# ---------------------------------------------------------------- meshes
def test_single_voxel_is_a_closed_unit_cube():
    d = _design(np.full((1, 1, 1), PASSIVE))
    parts = S.design_parts(d)
    assert [p.name for p in parts] == ["tissue_1"]
    assert parts[0].n_faces == 12
    m = S.merged_mesh(d)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(1.0)
    assert m.euler_number == 2


def test_two_tissue_bar_faces_per_tissue_are_exposed_faces_times_two():
    # passive at x=0, contractile at x=1: each voxel has 5 exposed faces;
    # the shared face is interior and is drawn by neither tissue
    body = np.array([[[PASSIVE]], [[CONTRACTILE]]])
    parts = {p.name: p for p in S.design_parts(_design(body))}
    assert parts["tissue_1"].n_faces == 10
    assert parts["tissue_2"].n_faces == 10
    assert parts["tissue_1"].color == CYAN and parts["tissue_2"].color == RED
    m = S.merged_mesh(_design(body))
    assert len(m.faces) == 20 and m.is_watertight
    assert m.volume == pytest.approx(2.0)


def test_l_tromino_and_cube_with_cavity():
    # 2x2x1 minus one corner: 3 voxels, 2 shared faces -> 18 - 4 = 14 quads
    body = np.array([[[1], [2]], [[1], [0]]])
    d = _design(body)
    sq = S.surface_quads(d.body)
    assert sq.n_quads == 14
    per = {p.name: p.n_faces for p in S.design_parts(d)}
    assert per == {"tissue_1": 2 * (5 + 4), "tissue_2": 2 * 5}
    # 3x3x3 with a hollow centre: 54 outer + 6 cavity faces, volume 26
    cube = np.ones((3, 3, 3), np.int8)
    cube[1, 1, 1] = 0
    m = S.merged_mesh(_design(cube))
    assert len(m.faces) == 2 * 60
    assert m.is_watertight
    assert m.volume == pytest.approx(26.0)


def test_face_normals_point_out_of_their_voxel():
    rng = np.random.default_rng(3)
    body = rng.integers(0, 3, (4, 3, 3)).astype(np.int8)
    d = _design(body)
    sq = S.surface_quads(d.body)
    for part in S.design_parts(d):
        v = part.vertices[part.faces]                       # (F, 3, 3)
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        centre = sq.centres[part.vertex_voxel[part.faces[:, 0]]]
        outward = (v.mean(axis=1) - centre)
        assert (np.einsum("ij,ij->i", n, outward) > 0).all()
    m = S.merged_mesh(d)
    assert m.volume == pytest.approx(d.n_voxels)


def test_example_blob_is_watertight_with_exact_volume(example_design):
    d = example_design("blob-example")
    m = S.merged_mesh(d)
    ex = S.surface_quads(d.body).n_quads
    assert sum(p.n_faces for p in S.design_parts(d)) == 2 * ex == len(m.faces)
    assert m.is_watertight
    assert m.volume == pytest.approx(d.n_voxels)


def test_export_glb_keeps_exactly_two_colours_and_stl_is_watertight(tmp_path):
    import trimesh

    body = np.array([[[1, 1]], [[2, 2]], [[1, 1]]])
    d = _design(body)
    glb = S.export_design(d, tmp_path / "d.glb")
    sc = trimesh.load(glb, force="scene")
    colours = set()
    n_faces = 0
    for g in sc.geometry.values():
        vc = g.visual.vertex_colors[:, :3]
        colours |= {tuple(int(x) for x in c) for c in np.unique(vc, axis=0)}
        n_faces += len(g.faces)
    assert colours == {CYAN, RED}
    assert n_faces == 2 * S.surface_quads(d.body).n_quads
    stl = S.export_design(d, tmp_path / "d.stl", scale=0.05)
    m = trimesh.load(stl)
    assert m.is_watertight
    assert m.volume == pytest.approx(6 * 0.05 ** 3)
    with pytest.raises(ValueError, match="obj"):
        S.export_design(d, tmp_path / "d.obj")


# ----------------------------------------------------------- phase map
def test_phase_colour_is_cyclic_and_bins_split_contractile_voxels():
    assert tuple(S.phase_colour(0.0)) == tuple(S.phase_colour(2 * math.pi))
    assert not np.array_equal(S.phase_colour(0.0), S.phase_colour(math.pi))
    assert S.phase_colour(0.0)[0] > 200  # phase 0 is red
    assert S.phase_bin(np.array([0.0, math.pi, -math.pi / 2, 2 * math.pi - 1e-9]), 4).tolist() == [0, 2, 3, 3]
    body = np.array([[[2]], [[2]], [[1]]])
    phase = np.array([[[0.0]], [[math.pi]], [[1.0]]])
    parts = S.design_parts(_design(body, phase), phase_map=True, bins=4)
    names = [p.name for p in parts]
    assert names == ["tissue_1", "phase_00", "phase_02"]
    assert parts[0].color == S.PHASE_MODE_PASSIVE
    assert parts[1].n_faces == 10 and parts[2].n_faces == 8
    assert parts[1].color != parts[2].color


# --------------------------------------------------------- trajectories
def _traj(d, shift_m, T=5, vs=VOXEL, body=None, label="upright"):
    body = d.body if body is None else body
    rest = np.argwhere(body > 0) * vs  # the engine's placement: centre = index * L
    t = np.linspace(0, 1, T)
    pos = rest[None] + t[:, None, None] * np.asarray(shift_m)[None, None]
    return S.TrajectoryData(t=t, com=pos.mean(axis=1), pos=pos, label=label)


def test_frames_translate_each_voxel_with_its_centre():
    d = _design(np.array([[[1, 2]], [[1, 1]]]))
    tr = _traj(d, (0.1, 0.0, 0.05))
    assert S.infer_voxel_size(d.body, tr.pos[0]) == pytest.approx(VOXEL)
    parts = S.design_parts(d)
    anim = S.make_animation(parts, d.body, tr)
    v0 = anim.frame_vertices(0)
    v_last = anim.frame_vertices(tr.n_frames - 1)
    for a, b in zip(v0, v_last):
        np.testing.assert_allclose(b - a, np.tile([2.0, 0.0, 1.0], (len(a), 1)), atol=1e-9)
    # frame 0 reproduces the lattice shape: the cube edges are one unit
    allv = np.concatenate(v0)
    np.testing.assert_allclose(allv.max(0) - allv.min(0), [2, 1, 2])
    np.testing.assert_allclose(anim.com[-1] - anim.com[0], [2.0, 0.0, 1.0])
    assert anim.frame_at_time(0.3) == 1 and anim.frame_at_time(99) == tr.n_frames - 1
    assert S.com_segments(anim.com).shape == (tr.n_frames - 1, 2, 3)


def test_per_voxel_motion_moves_only_that_voxels_faces():
    d = _design(np.array([[[1]], [[2]]]))
    tr = _traj(d, (0, 0, 0), T=2)
    tr.pos = tr.pos.copy()
    tr.pos[1, 1] += [0.0, 0.0, 0.025]  # contractile voxel up half a voxel
    anim = S.make_animation(S.design_parts(d), d.body, tr, scale_voxels=False)
    (p0, p1), (c0, c1) = zip(anim.frame_vertices(0), anim.frame_vertices(1))  # (passive, contractile)
    np.testing.assert_allclose(p1, p0)
    np.testing.assert_allclose(c1 - c0, np.tile([0, 0, 0.5], (len(c0), 1)))


def test_actuated_voxels_grow_with_their_neighbour_spacing():
    # two voxels whose centres move from 1 to 1.5 edges apart (+50 % length,
    # the actuation amplitude of S3): each is drawn 1.5 edges wide
    d = _design(np.array([[[1]], [[2]]]))
    tr = _traj(d, (0, 0, 0), T=2)
    tr.pos = tr.pos.copy()
    tr.pos[1, 1, 0] += 0.025
    anim = S.make_animation(S.design_parts(d), d.body, tr)
    np.testing.assert_allclose(anim.scales, [[1, 1], [1.5, 1.5]])
    v = np.concatenate(anim.frame_vertices(1))
    np.testing.assert_allclose(v.max(0) - v.min(0), [3.0, 1.5, 1.5])
    v0 = np.concatenate(anim.frame_vertices(0))
    np.testing.assert_allclose(v0.max(0) - v0.min(0), [2.0, 1.0, 1.0])


def test_inverted_trajectory_finds_the_inverted_body():
    body = np.zeros((3, 2, 2), np.int8)
    body[:, :, 0] = PASSIVE
    body[0, 0, 1] = CONTRACTILE
    d = _design(body)
    inv = S.invert_body(d.body)
    assert inv[0, 1, 0] == CONTRACTILE and (inv[:, :, 1] == PASSIVE).all() and np.count_nonzero(inv[:, :, 0]) == 1
    tr = _traj(d, (0.05, 0, 0), body=inv, label="inverted")
    b, _, how = S.body_for_trajectory(d, tr)
    assert how == "inverted about x"
    np.testing.assert_array_equal(b, inv)
    up = _traj(d, (0.05, 0, 0))
    b2, _, how2 = S.body_for_trajectory(d, up)
    assert how2 == "identity" and np.array_equal(b2, d.body)
    with pytest.raises(ValueError, match="voxels"):
        S.body_for_trajectory(_design(np.ones((2, 1, 1))), up)


def test_load_trajectory_checks_fields(tmp_path):
    d = _design(np.ones((2, 1, 1)))
    tr = synthetic_trajectory(d, seconds=0.5)
    p = tmp_path / "d.noisy03.trajectory.npz"
    np.savez(p, **tr)
    got = S.load_trajectory(p)
    assert got.label == "noisy03" and got.n_frames == 16 and got.n_voxels == 2
    assert S.trajectory_label(tmp_path / "d.trajectory.npz", "d") == "upright"
    bad = tmp_path / "bad.npz"
    np.savez(bad, t=tr["t"], pos=tr["pos"])
    with pytest.raises(S.TrajectoryError, match="'com'"):
        S.load_trajectory(bad)
    np.savez(bad, t=tr["t"], com=tr["com"][:3], pos=tr["pos"])
    with pytest.raises(S.TrajectoryError, match="com"):
        S.load_trajectory(bad)
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(S.TrajectoryError, match="junk.npz"):
        S.load_trajectory(tmp_path / "junk.npz")


# --------------------------------------------- build orientation, layers
def test_parse_rotation_forms():
    assert np.array_equal(S.parse_rotation(0), np.eye(3, dtype=int))
    R = S.parse_rotation("[[0,0,1],[0,1,0],[-1,0,0]]")
    assert R is not None and R.tolist() == [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
    assert np.array_equal(S.parse_rotation("1 0 0 0 1 0 0 0 1"), np.eye(3, dtype=int))
    assert S.parse_rotation("") is None and S.parse_rotation("garbage") is None
    assert S.parse_rotation([[-1, 0, 0], [0, 1, 0], [0, 0, 1]]) is None  # a mirror, not a rotation
    assert S.parse_rotation({"rotation": 0}) is not None


def test_layer_bands_follow_the_build_axis():
    body = np.zeros((2, 2, 3), np.int8)
    body[:, :, 0] = PASSIVE
    body[:, :, 1] = CONTRACTILE
    body[0, :, 2] = PASSIVE
    bands = S.layer_bands(body)
    assert [b.axis for b in bands] == [2, 2, 2]
    assert [b.tissues for b in bands] == [{1: 4, 2: 0}, {1: 0, 2: 4}, {1: 2, 2: 0}]
    assert [b.lo[2] for b in bands] == [0, 1, 2]
    # a rotation taking design +x to build +z: layers are x-slices, ventral x=0
    R = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]])
    assert S.build_up_axis(R) == (0, 1)
    xb = S.layer_bands(body, R)
    assert len(xb) == 2 and all(b.axis == 0 for b in xb)
    assert xb[0].tissues == {1: 4, 2: 2} and xb[1].tissues == {1: 2, 2: 2}
    # and one taking -x up: ventral layer is x=1
    assert S.build_up_axis(R.T) == (0, -1)
    assert S.layer_bands(body, R.T)[0].lo[0] == 1


def test_floor_and_camera_sit_outside_the_content():
    cx, cy, size = S.floor_extent([np.array([[0, 0, 0], [8, 8, 7]])])
    assert (cx, cy) == (4, 4) and size >= 14
    pos, look = S.camera_for(np.zeros(3), np.array([8, 8, 7]))
    assert np.linalg.norm(np.subtract(pos, look)) > np.linalg.norm([8, 8, 7]) / 2


# -------------------------------------------------------------- catalog
def test_catalog_reads_results_dir_and_survives_broken_file(tmp_path):
    root = write_sample_results(tmp_path / "results")
    cat = build_catalog([root])
    ids = [c.id for c in cat.candidates]
    assert ids == ["c1-r003", "c1-r011", "c1-r007", "c1-r099"]  # robustness rank order, broken last
    broken = cat.candidates[-1]
    assert broken.error and "c1-r099.design.json" in broken.error and "JSON" in broken.error
    assert broken.design is None
    c7 = cat.by_key("c1/c1-r007")
    assert c7.cycle == 1 and c7.run == 7 and c7.robustness_rank == 3
    assert c7.selected and c7.selected_path.name == "c1-r007.design.json"
    assert c7.verdicts == {"B1": "pass", "B2": "pass", "B3": "pass"} and c7.passes_build_filter
    assert set(c7.trajectories) == {"upright", "inverted", "noisy00", "noisy01", "noisy02"}
    assert c7.structure[0]["structural_error_um"] == "312.5"
    assert [(t.organism, t.orientation) for t in c7.lab_tracks] == [("org1", "upright"), ("org2", "inverted")]
    np.testing.assert_allclose(c7.lab_tracks[0].xy_um[-1], [1800.0, 480.0])
    # org2 was filmed with the body's +x along the video's +y: turned back into the design frame
    np.testing.assert_allclose(c7.lab_tracks[1].xy_um[-1], [1200.0, 0.0], atol=1e-9)
    assert [(r.orientation, r.run) for r in c7.silico_runs] == [("upright", 0), ("upright", 1),
                                                                ("inverted", 0), ("inverted", 1)]
    # 900 um at 2125 um per simulated metre (1 voxel = 850/8 um = 0.05 m)
    assert np.linalg.norm(c7.silico_runs[0].xy_m[-1]) == pytest.approx(900 / 2125)
    c3 = cat.by_key("c1/c1-r003")
    assert c3.verdicts["B3"] == "fail" and "50.0 % passive" in c3.reasons["B3"]
    assert not c3.selected and c3.passes_build_filter is False
    assert [c.id for c in cat.filtered(show="selected")] == ["c1-r007"]
    assert [c.id for c in cat.filtered(show="fails B1-B3")] == ["c1-r003", "c1-r011"]
    assert [c.id for c in cat.filtered(show="unreadable")] == ["c1-r099"]
    assert [c.id for c in cat.filtered("r011")] == ["c1-r011"]
    assert cat.by_key("c1/c1-r011").label() == "c1-r011 · fails B2 · run 11 · robustness #2 · cycle 1"
    assert c7.label() == "★ c1-r007 · passes B1-B3 · selected for build · run 7 · robustness #3 · cycle 1"
    assert cat.by_key("c1/c1-r099").label() == "c1-r099 · unreadable file · cycle 1"


def test_catalog_marks_a_fallback_selection_as_sent_to_the_lab(tmp_path):
    """No design passes B1-B3; the build filter's fallback passed the best
    ranked one on (selected=fallback, extra.build.forced): the viewer marks
    it as the design the lab got, and says it fails B3 (S7.2)."""
    root = write_sample_results(tmp_path / "results", fallback=True)
    pdf = root / "cycle1" / "protocols" / "c1-r003" / "protocol.pdf"
    pdf.parent.mkdir(parents=True)
    pdf.write_bytes(b"%PDF-1.4 placeholder")
    cat = build_catalog([root])
    c3 = cat.by_key("c1/c1-r003")
    assert c3.selected and c3.fallback and c3.forced == ["B3"]
    assert c3.selected_path.parent.name == "selected"
    assert c3.protocol_path == pdf
    assert c3.selection_text() == "sent to the lab as fallback (fails B3)"
    assert c3.label().startswith("★ c1-r003 · fails B3 · sent to the lab as fallback (fails B3)")
    assert [c.id for c in cat.filtered(show="selected")] == ["c1-r003"]
    c11 = cat.by_key("c1/c1-r011")
    assert not c11.selected and not c11.fallback and c11.protocol_path is None
    # the CSV alone says so too (the selected/ copy gone)
    (root / "cycle1" / "build_filter" / "selected" / "c1-r003.design.json").unlink()
    c3 = build_catalog([root]).by_key("c1/c1-r003")
    assert c3.selected and c3.fallback and c3.selection_text() == "sent to the lab as fallback (fails B3)"


def test_catalog_tolerates_bad_tables(tmp_path):
    root = write_sample_results(tmp_path / "results", lab=False)
    (root / "cycle1" / "robustness" / "robustness.csv").write_text("")
    (root / "cycle1" / "build_filter" / "build_filter.csv").write_text("id,B1,weird\nc1-r007,maybe,1\n")
    (root / "cycle1" / "transfer" / "silico").mkdir(parents=True)
    (root / "cycle1" / "transfer" / "silico" / "c1-r007.json").write_text('{"runs": []}')
    cat = build_catalog([root])
    assert any("robustness.csv" in p and "empty" in p for p in cat.problems)
    assert any("c1-r007.json" in p and "um_per_m" in p for p in cat.problems)
    c7 = cat.by_key("c1/c1-r007")
    assert c7.robustness_rank is None and c7.verdicts["B1"] is None
    assert c7.design is not None and c7.selected  # the selected/ copy still marks it


def test_catalog_errors_for_missing_or_empty_dirs_and_design_file_lists(tmp_path):
    with pytest.raises(CatalogError, match="no such file"):
        build_catalog([tmp_path / "nope"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(CatalogError, match="no design files"):
        build_catalog([tmp_path / "empty"])
    good = _design(np.ones((2, 2, 1)), id="good")
    good.save(tmp_path / "good.design.json")
    (tmp_path / "bad.design.json").write_text('{"format": "xenoloop.design/1", "id": "bad", "body": [[[7]]], "phase": [[[0]]]}')
    np.savez(tmp_path / "good.trajectory.npz", **synthetic_trajectory(good, seconds=0.2))
    cat = build_catalog([tmp_path / "good.design.json", tmp_path / "bad.design.json"])
    assert [c.ok for c in cat.candidates] == [True, False]
    assert "body" in cat.candidates[1].error and "bad.design.json" in cat.candidates[1].error
    assert list(cat.candidates[0].trajectories) == ["upright"]


def test_cli_check_and_errors(tmp_path, capsys):
    from stages.cli import main

    root = write_sample_results(tmp_path / "r")
    assert main(["view", str(root), "--check"]) == 0
    out = capsys.readouterr()
    assert "4 candidate(s), 1 unreadable" in out.out and "c1-r099" in out.err
    assert main(["view", str(tmp_path / "missing")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_find_rotation_recovers_the_inversion():
    body = np.zeros((3, 2, 2), np.int8)
    body[:, :, 0] = PASSIVE
    body[0, 0, 1] = CONTRACTILE
    Q = S.find_rotation(body, S.invert_body(body))
    assert Q is not None and Q.tolist() == [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
    assert S.find_rotation(body, body).tolist() == np.eye(3, dtype=int).tolist()
    assert S.find_rotation(body, np.ones((3, 2, 2), np.int8)) is None
    # bands of the inverted body with the composed rotation: the build's up
    # axis is the inverted body's -z, so its ventral layer is the top one
    bands = S.layer_bands(S.invert_body(body), np.eye(3, dtype=int) @ Q.T)
    assert bands[0].axis == 2 and bands[0].sign == -1 and bands[0].tissues == {1: 6, 2: 0}


def test_diverged_frames_freeze_instead_of_nan():
    d = _design(np.ones((2, 1, 1)))
    tr = _traj(d, (0.05, 0, 0), T=4)
    tr.pos = tr.pos.copy()
    tr.pos[2:, 1] = np.nan
    tr.com = tr.com.copy()
    tr.com[3] = np.inf
    anim = S.make_animation(S.design_parts(d), d.body, tr)
    assert np.isfinite(anim.centres).all() and np.isfinite(anim.com).all()
    np.testing.assert_allclose(anim.centres[3, 1], anim.centres[1, 1])
    assert all(np.isfinite(v).all() for v in anim.frame_vertices(3))


def test_prepare_and_export_refuse_ids_that_leave_their_folder(tmp_path, example_design):
    """An id set in memory (bypassing the loader's check) still cannot make
    view --prepare or the viewer's export write outside their folder."""
    from pipeline.io import output_path
    from pipeline.viewer.catalog import Candidate
    from pipeline.viewer.prepare import prepare_trajectories

    d = example_design("bar422-wave")
    d.id = "../../escaped"
    out = tmp_path / "deep" / "er" / "traj"
    with pytest.raises(ValueError, match="refusing to write"):
        prepare_trajectories([Candidate(key="k", id=d.id, path=None, design=d)], out, seconds=0.05)
    assert not list(tmp_path.rglob("escaped*"))
    with pytest.raises(ValueError, match="refusing to write"):
        output_path(tmp_path / "exports", f"{d.id}.glb")
