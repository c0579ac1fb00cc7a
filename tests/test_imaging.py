"""Structural transfer (thesis S9.1, Fig. S8): autocrop, k-means labels,
renderer, Hausdorff, and the structural error ranking designs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import CONTRACTILE, PASSIVE, load_design
from pipeline.imaging.autocrop import AutocropError, autocrop
from pipeline.imaging.hausdorff import hausdorff, pixel_points
from pipeline.imaging.render import render
from pipeline.imaging.segment import colour_roles, allowed_permutations, kmeans_clusters, match_labels
from pipeline.imaging.structure import PoseGrid, render_views, score_picture, save_overlay
from pipeline.virtual_lab.images import fluorescence_picture, layer_cardiac_deeper

ROOT = Path(__file__).resolve().parents[1]
BLOB = ROOT / "examples/designs/blob-example.design.json"
BAR = ROOT / "examples/designs/bar422-wave.design.json"


# -- autocrop -------------------------------------------------------------
def _ellipse_picture(rng, bg=0.08, noise=0.03, gradient=0.0):
    h, w = 240, 320
    yy, xx = np.mgrid[0:h, 0:w]
    img = bg + noise * rng.standard_normal((h, w, 3)) + gradient * (xx / w)[..., None]
    org = ((xx - 190) / 60.0) ** 2 + ((yy - 100) / 40.0) ** 2 <= 1.0   # bbox x 130..250, y 60..140
    img[org, 1] += 0.6
    img[org, 0] += 0.1
    img[20:23, 30:33] += 0.9                                           # a bright speck of debris
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


@pytest.mark.parametrize("bg,noise,gradient", [(0.0, 0.01, 0.0), (0.08, 0.03, 0.0), (0.05, 0.02, 0.15)])
def test_autocrop_finds_organism_on_noisy_background(bg, noise, gradient):
    # backgrounds above the paper's 10/255 threshold (0.08 = 20/255) and a
    # brightness gradient must not swallow the frame; the speck is ignored
    rng = np.random.default_rng(0)
    c = autocrop(_ellipse_picture(rng, bg, noise, gradient))
    x, y, w, h = c.bbox
    assert abs(x - 130) <= 4 and abs(y - 60) <= 4
    assert abs(w - 121) <= 8 and abs(h - 81) <= 8
    assert c.rgb.shape == (50, 50, 3) and c.mask.shape == (50, 50)
    assert c.mask.mean() == pytest.approx(math.pi / 4, abs=0.06)     # ellipse fills pi/4 of its box
    assert c.feret_px == pytest.approx(120, abs=6)


def test_autocrop_rejects_black_picture():
    with pytest.raises(AutocropError):
        autocrop(np.zeros((100, 100, 3), np.uint8))


# -- k-means + label matching ---------------------------------------------
def _three_region_crop(passive_rgb, contractile_rgb, rng):
    lab = np.zeros((50, 50), np.int8)
    lab[10:40, 5:30] = PASSIVE
    lab[10:40, 30:45] = CONTRACTILE
    rgb = np.zeros((50, 50, 3))
    rgb[lab == PASSIVE] = passive_rgb
    rgb[lab == CONTRACTILE] = contractile_rgb
    rgb += 0.03 * rng.standard_normal(rgb.shape)
    return np.clip(rgb, 0, 1), lab


@pytest.mark.parametrize("tints", [((0.1, 0.8, 0.1), (0.8, 0.1, 0.1)),      # the composite convention
                                   ((0.1, 0.7, 0.8), (0.9, 0.5, 0.1)),      # cyan GFP, orange tdTomato
                                   ((0.05, 0.3, 0.05), (0.9, 0.85, 0.2))])  # dim green, bleeding red
def test_kmeans_labels_map_to_the_right_tissues(tints):
    rng = np.random.default_rng(1)
    rgb, truth = _three_region_crop(*tints, rng)
    mask = truth > 0
    cl = kmeans_clusters(rgb, mask)
    roles = colour_roles(rgb, cl, mask)
    labels, mapping = match_labels(cl, truth, allowed_permutations(roles))
    assert np.mean(labels == truth) > 0.99
    # the colours alone already say which cluster is which tissue
    labels2, _ = match_labels(cl, np.where(truth > 0, 3 - truth, 0), allowed_permutations(roles))
    assert np.mean(labels2 == truth) > 0.99


def test_matching_uses_largest_not_least_overlap():
    # the published script matched clusters by LEAST overlap (docs/architecture.md "Where the published code and the thesis text differ"); here
    # cluster ids are an arbitrary permutation and must be undone exactly
    truth = np.zeros((10, 10), np.int8)
    truth[:, 4:7] = 1
    truth[:, 7:] = 2
    clusters = np.array([2, 0, 1], np.int8)[truth]   # none->2, passive->0, contractile->1
    labels, mapping = match_labels(clusters, truth)
    assert mapping == (1, 2, 0)
    assert np.array_equal(labels, truth)


# -- Hausdorff ------------------------------------------------------------
def test_hausdorff_hand_computed():
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[0.0, 0.0], [4.0, 0.0]])
    h = hausdorff(a, b)
    # a->b: (1,0) is 1 from (0,0); b->a: (4,0) is 3 from (1,0)
    assert h.forward == pytest.approx(1.0) and h.backward == pytest.approx(3.0)
    assert h.distance == pytest.approx(3.0)
    assert h.worst == ((1.0, 0.0), (4.0, 0.0))
    assert hausdorff([[0, 0]], [[3, 4]]).distance == pytest.approx(5.0)
    assert hausdorff(np.zeros((0, 2)), np.zeros((0, 2))).distance == 0.0
    assert math.isinf(hausdorff([[0, 0]], np.zeros((0, 2))).distance)


def test_pixel_points_anisotropic_scale():
    m = np.zeros((4, 4), bool)
    m[0, 0] = m[3, 1] = True
    pts = pixel_points(m, (2.0, 10.0))
    assert pts.tolist() == [[1.0, 5.0], [3.0, 35.0]]
    # 2 um per column, 10 um per row: distance between the two pixel centres
    assert hausdorff(pts[:1], pts[1:]).distance == pytest.approx(math.hypot(2, 30))


# -- renderer -------------------------------------------------------------
def test_render_z_buffer_and_orientation():
    body = np.zeros((2, 1, 2), np.int8)
    body[:, 0, 0] = CONTRACTILE        # ventral layer
    body[:, 0, 1] = PASSIVE            # dorsal layer on top
    top = render(body, 90, -90, 0, size=(10, 20)).labels
    assert np.all(top == PASSIVE)      # from above only the dorsal layer shows
    bottom = render(body, -90, -90, 0, size=(10, 20)).labels
    assert np.all(bottom == CONTRACTILE)
    side = render(body, 0, -90, 0, size=(20, 20)).labels   # camera on -y, x to the right, z up
    assert np.all(side[:10] == PASSIVE) and np.all(side[10:] == CONTRACTILE)
    bar = np.array([[[PASSIVE]], [[CONTRACTILE]]], np.int8)  # x = 0 passive, x = 1 contractile
    s = render(bar, 0, -90, 0, size=(10, 20)).labels
    assert np.all(s[:, :10] == PASSIVE) and np.all(s[:, 10:] == CONTRACTILE)
    r = render(bar, 0, -90, 90, size=(20, 10)).labels    # image turned 90 deg counter-clockwise
    assert np.all(r[:10] == CONTRACTILE) and np.all(r[10:] == PASSIVE)


def test_pose_grid_paper_preset_is_the_papers():
    poses = PoseGrid.paper().poses()
    assert len(poses) == 11 * 7 * 4
    assert poses[0] == (-40.0, -120.0, 0.0) and poses[-1] == (60.0, -60.0, 30.0)
    assert PoseGrid.from_dict("paper") == PoseGrid.from_dict({"preset": "paper"}) == PoseGrid.paper()
    assert len(PoseGrid.from_dict({"preset": "paper", "step": 20}).poses()) == 6 * 4 * 2
    with pytest.raises(ValueError, match="elevation"):
        PoseGrid.from_dict({"elevation": 5})
    with pytest.raises(ValueError, match="preset"):
        PoseGrid.from_dict("upright")
    with pytest.raises(ValueError, match="unknown key 'rotaton'"):
        PoseGrid.from_dict({"rotaton": [0, 90]})


def test_default_grid_searches_every_in_plane_rotation_once():
    g = PoseGrid()
    rots = sorted({r for _, _, r in g.poses()})
    assert rots == [10.0 * k for k in range(36)]          # 0..350: the whole turn, 360 = 0 not twice
    assert len(g.poses()) == 11 * 7 * 36
    assert len(PoseGrid.from_dict({"rotation": [-180, 180], "step": 30}).poses()) == 4 * 3 * 12
    # a periodic range has no edge; the others do
    assert g.on_edge({"elevation": 0, "azimuth": -90, "rotation": 0}) == []
    assert g.on_edge({"elevation": 60, "azimuth": -120, "rotation": 350}) == [
        "elevation 60 (high end of -40..60)", "azimuth -120 (low end of -120..-60)"]
    assert PoseGrid.paper().on_edge({"elevation": 0, "azimuth": -90, "rotation": 30}) == [
        "rotation 30 (high end of 0..30)"]


# -- structural error ranks the built design first ------------------------
_CACHE: dict = {}   # rendered views, shared by the tests below (the paper's 308-pose grid)

@pytest.fixture(scope="module")
def candidates():
    blob = load_design(BLOB)
    bar = load_design(BAR)
    deeper = blob.with_body(layer_cardiac_deeper(blob.body), id="cardiac-deeper")
    swapped = blob.with_body(np.where(blob.body > 0, 3 - blob.body, 0), id="tissues-swapped")
    return blob, [blob, bar, deeper, swapped]


def test_true_design_beats_distractors_on_virtual_lab_pictures(candidates, tmp_path):
    blob, designs = candidates
    cache = _CACHE
    for seed in range(2):
        img, truth = fluorescence_picture(blob.body, np.random.default_rng(100 + seed))
        pic, scores = score_picture(img, designs, um_per_px=(850 / 8) / truth.px_per_voxel, cache=cache)
        by = {s.design: s for s in scores}
        assert scores[0].design == blob.id, [(s.design, s.structural_error_um) for s in scores]
        assert by[blob.id].error_fraction < 0.15
        for other in ("bar422-wave", "cardiac-deeper", "tissues-swapped"):
            assert by[other].structural_error_um > 1.5 * by[blob.id].structural_error_um
        # the search's pose is close to the truth (10-degree grid)
        assert abs(by[blob.id].pose["azimuth"] - truth.azimuth) <= 25
        s = by[blob.id]
        assert s.structural_error_um == pytest.approx(max(s.hausdorff_um.values()))
        assert s.iou["passive"] > 0.7 and s.iou["contractile"] > 0.6
    save_overlay(tmp_path / "o.png", pic, scores[0])
    assert (tmp_path / "o.png").stat().st_size > 5000


def _matplotlib_voxels(body, elev, azim, size=220, background="black"):
    """An independent renderer: matplotlib's own 3-D voxels, perspective
    projection, its own shading and colours (not the virtual lab's)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = np.empty(body.shape, object)
    colors[body == PASSIVE] = "#7fff6a"
    colors[body == CONTRACTILE] = "#ff7050"
    fig = plt.figure(figsize=(size / 100, size / 100), dpi=100, facecolor=background)
    ax = fig.add_subplot(projection="3d", facecolor=background)
    ax.voxels(body > 0, facecolors=colors, edgecolor=None, shade=True)
    ax.set_box_aspect(body.shape)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img


def test_independent_renderer_pictures_rank_the_true_design_first(candidates):
    blob, designs = candidates
    cache = _CACHE
    for elev, azim, bg in ((20, -80, "black"), (45, -100, "white")):
        img = _matplotlib_voxels(blob.body, elev, azim, background=bg)
        _, scores = score_picture(img, designs, cache=cache)
        assert scores[0].design == blob.id, [(s.design, s.structural_error_um) for s in scores]
        assert scores[0].error_fraction < 0.25


def test_fast_grid_search_equals_brute_force_hausdorff(candidates):
    """The distance-transform search picks the same pose and error as
    scipy's directed_hausdorff evaluated at every pose."""
    from pipeline.imaging.structure import prepare_picture, score_views

    blob, _ = candidates
    img, truth = fluorescence_picture(blob.body, np.random.default_rng(9))
    pic = prepare_picture(img)
    views = render_views(blob, PoseGrid(step=30))
    s = score_views(pic, views, um_per_px=7.0)
    _, _, bw, bh = pic.crop.bbox
    sx, sy = bw * 7.0 / 50, bh * 7.0 / 50
    errs = []
    for sil in views.labels:
        vivo, _ = match_labels(pic.clusters, sil, pic.allowed)
        errs.append(max(hausdorff(pixel_points(sil == t, (sx, sy)), pixel_points(vivo == t, (sx, sy))).distance
                        for t in (PASSIVE, CONTRACTILE)))
    i = int(np.argmin(errs))
    assert s.structural_error_um == pytest.approx(errs[i], rel=1e-9)
    assert (s.pose["elevation"], s.pose["azimuth"], s.pose["rotation"]) == views.poses[i]


# -- pictures at any in-plane rotation, and mirrored ones ---------------------
_ROT_CACHE: dict = {}


@pytest.fixture(scope="module")
def upright_picture():
    blob = load_design(BLOB)
    img, truth = fluorescence_picture(blob.body, np.random.default_rng(100))
    return blob, img, (850 / 8) / truth.px_per_voxel


@pytest.mark.parametrize("k", [1, 2, 3])
def test_rotated_picture_scores_within_10_percent_of_upright(upright_picture, k):
    blob, img, um = upright_picture
    _, (up,) = score_picture(img, [blob], um_per_px=um, cache=_ROT_CACHE)
    _, (rot,) = score_picture(np.rot90(img, k).copy(), [blob], um_per_px=um, cache=_ROT_CACHE)
    assert rot.structural_error_um <= 1.10 * up.structural_error_um, (k, up.structural_error_um,
                                                                     rot.structural_error_um)
    assert (rot.pose["rotation"] - up.pose["rotation"]) % 360 == pytest.approx(90 * k)
    # the paper's 0..30 deg grid cannot follow the turn (why the default changed)
    if k in (1, 3):
        _, (paper,) = score_picture(np.rot90(img, k).copy(), [blob], um_per_px=um, grid=PoseGrid.paper(),
                                    cache=_ROT_CACHE)
        assert paper.structural_error_um > 1.5 * up.structural_error_um


def test_mirrored_picture_matches_with_the_mirror_search(upright_picture):
    blob, img, um = upright_picture
    grid = PoseGrid(mirror=True)
    _, (up,) = score_picture(img, [blob], um_per_px=um, grid=grid, cache=_ROT_CACHE)
    for flipped in (img[:, ::-1], img[::-1]):            # left-right and top-bottom flips
        _, (m,) = score_picture(flipped.copy(), [blob], um_per_px=um, grid=grid, cache=_ROT_CACHE)
        assert m.structural_error_um <= 1.10 * up.structural_error_um
        assert m.pose["mirrored"] is True
    assert up.pose["mirrored"] is False


def test_mirrored_flag_in_metadata_flips_the_picture_back(tmp_path, upright_picture):
    import cv2
    import yaml

    from pipeline.labdata.loader import load_organism

    blob, img, um = upright_picture
    (tmp_path / "images").mkdir()
    cv2.imwrite(str(tmp_path / "images/up.png"), np.ascontiguousarray(img[..., ::-1]))
    cv2.imwrite(str(tmp_path / "images/flip.png"), np.ascontiguousarray(img[:, ::-1, ::-1]))
    (tmp_path / "metadata.yaml").write_text(yaml.safe_dump({"design_id": blob.id, "images": [
        {"file": "images/up.png"}, {"file": "images/flip.png", "mirrored": True}]}))
    org, errs = load_organism(tmp_path, [blob.id])
    assert errs == [] and [i.mirrored for i in org.images] == [False, True]
    np.testing.assert_array_equal(org.images[0].rgb, org.images[1].rgb)


def test_best_pose_on_the_edge_of_the_searched_range_is_flagged():
    """A picture taken from outside the azimuth range: the best pose ends
    on the range's edge, and the score says so."""
    bar = load_design(BAR)
    img, _ = fluorescence_picture(bar.body, np.random.default_rng(5), pose=(50.0, -15.0, 0.0), warp=0.0)
    grid = PoseGrid(elevation=(0.0, 20.0), azimuth=(-120.0, -60.0), step=20)
    _, (s,) = score_picture(img, [bar], grid=grid)
    assert s.pose_on_edge and any(e.startswith(("elevation 20", "azimuth -60", "azimuth -120"))
                                  for e in s.pose_on_edge)
    assert s.to_dict()["pose_on_edge"] == s.pose_on_edge
