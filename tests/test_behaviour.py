"""Behavioural transfer (thesis S9.1, Fig. 7.4): smoothing, heading,
inversion, and the statistics on the paper's own numbers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from pipeline.behaviour.silico import inverted, noisy_copies, simulate_behaviour
from pipeline.behaviour.stats import (benjamini_hochberg, displacement_test, heading_test, pair_vivo,
                                      significance)
from pipeline.behaviour.tracks import direction4, mean_heading, smooth_xy, summarise, wrap_deg
from pipeline.design import CONTRACTILE, load_design
from pipeline.labdata.loader import Track

ROOT = Path(__file__).resolve().parents[1]
BLOB = ROOT / "examples/designs/blob-example.design.json"


# -- statistics on the paper's counts ---------------------------------------
def test_heading_binomial_reproduces_paper():
    # S9.1: 5 of 6 organisms moved forward, null q = 1/4 -> p = 4.6e-3
    r = heading_test(5, 6)
    assert r.p == pytest.approx(4.6e-3, rel=0.01)
    assert r.p == pytest.approx(6 * 0.25 ** 5 * 0.75 + 0.25 ** 6, rel=1e-12)
    assert "binomtest" in r.test and 'alternative="greater"' in r.test
    assert heading_test(6, 6).p == pytest.approx(0.25 ** 6)
    assert heading_test(0, 0).p is None


def test_benjamini_hochberg_on_paper_p_values_gives_papers_levels():
    # S9.1: heading 4.6e-3, in vivo 2.6e-5, in silico 9.7e-5; after FDR
    # control rejected at 0.01, 0.0001 and 0.001 respectively
    h = heading_test(5, 6)
    v = displacement_test("vivo", [1.0], [0.0])
    s = displacement_test("silico", [1.0], [0.0])
    h.p, v.p, s.p = 4.6e-3, 2.6e-5, 9.7e-5
    benjamini_hochberg([h, v, s])
    assert h.p_bh == pytest.approx(4.6e-3)
    assert v.p_bh == pytest.approx(3 * 2.6e-5)
    assert s.p_bh == pytest.approx(1.5 * 9.7e-5)
    assert [significance(t.p_bh) for t in (h, v, s)] == [0.01, 0.0001, 0.001]


def test_wilcoxon_exact_on_hand_made_pairs():
    up = np.arange(1, 11, dtype=float) + 10
    down = np.zeros(10)
    r = displacement_test("x", up, down)
    # all 10 differences negative: exact two-sided p = 2 / 2^10
    assert r.p == pytest.approx(2 / 2 ** 10)
    assert r.statistic == 0.0 and r.n == 10
    assert displacement_test("x", [1, 2], [1, 2]).p == 1.0
    with pytest.raises(ValueError, match="upright"):
        displacement_test("x", [1, 2], [1])


def test_vivo_pairing_rules():
    # one inverted run is the post-treatment value of every upright run (S9.1)
    assert pair_vivo([(1, 5.0), (2, 6.0)], [(None, 1.0)]) == [(5.0, 1.0), (6.0, 1.0)]
    # by trial number when both sides have them (a lost trial drops out)
    assert pair_vivo([(1, 5.0), (3, 7.0), (4, 8.0)], [(1, 1.0), (2, 2.0), (3, 3.0)]) == [(5.0, 1.0), (7.0, 3.0)]
    assert pair_vivo([(None, 5.0), (None, 6.0)], [(None, 1.0), (None, 2.0)]) == [(5.0, 1.0), (6.0, 2.0)]
    assert pair_vivo([], [(1, 1.0)]) == []


# -- tracks -------------------------------------------------------------------
def _track(t, x, y, fps, axis=0.0, orientation="upright"):
    return Track(name="t.csv", path="t.csv", orientation=orientation, t=np.asarray(t, float),
                 x_um=np.asarray(x, float), y_um=np.asarray(y, float), fps=fps, body_axis_deg=axis)


def test_smoothing_sigma_is_in_frames():
    fps, sigma_s = 30.0, 30.0
    t = np.arange(0, 600, 1 / fps)
    rng = np.random.default_rng(0)
    x = rng.normal(0, 5, len(t))
    _, xs, _ = smooth_xy(t, x, x, fps, sigma_s)
    assert np.allclose(xs, gaussian_filter1d(x, sigma_s * fps, mode="nearest"))


def test_heading_in_design_frame_and_directions():
    # organism moves 1 um/s along its designed +x, but the camera sees the
    # body axis at 30 degrees; 10-minute track at 30 fps like the paper
    fps = 30.0
    t = np.arange(0, 600, 1 / fps)
    a = math.radians(30)
    s = summarise(_track(t, t * math.cos(a), t * math.sin(a), fps, axis=30.0), sigma_s=30.0)
    assert s.heading_deg == pytest.approx(0.0, abs=1e-6)
    # smoothing (mode nearest) shortens a straight run by ~2 x 0.4 sigma x speed
    assert 500 < s.displacement_um < 600 and not s.short
    assert direction4(10, 0) == "forward" and direction4(100, 0) == "left"
    assert direction4(-100, 0) == "right" and direction4(180, 0) == "backward"
    assert direction4(-170, 170) == "forward"
    assert wrap_deg(190) == -170 and wrap_deg(-180) == 180
    assert mean_heading([[1, 0], [0, 1]]) == pytest.approx(45)


# -- inversion and noise --------------------------------------------------------
def test_inverted_is_180_degrees_about_the_transverse_plane():
    d = load_design(BLOB)
    inv = inverted(d)
    X, Y, Z = d.shape
    assert inv.shape == d.shape
    for (x, y, z) in [(2, 0, 3), (4, 5, 0), (7, 3, 2)]:
        assert inv.body[x, Y - 1 - y, Z - 1 - z] == d.body[x, y, z]
        assert inv.phase[x, Y - 1 - y, Z - 1 - z] == d.phase[x, y, z]
    # contractile tissue was ventral (low z); inverted it is dorsal
    zc = np.argwhere(d.body == CONTRACTILE)[:, 2].mean()
    zi = np.argwhere(inv.body == CONTRACTILE)[:, 2].mean()
    assert zi == pytest.approx(Z - 1 - zc)


def test_noisy_copies_add_phase_noise_to_contractile_cells_only():
    d = load_design(BLOB)
    c = noisy_copies(d, 3, 0.4 * math.pi, seed=5)
    again = noisy_copies(d, 3, 0.4 * math.pi, seed=5)
    con = d.body == CONTRACTILE
    diff = np.concatenate([(x.phase - d.phase)[con] for x in c])
    assert diff.std() == pytest.approx(0.4 * math.pi, rel=0.1)
    assert all(np.array_equal(x.phase[~con], d.phase[~con]) for x in c)
    assert all(np.array_equal(a.phase, b.phase) for a, b in zip(c, again))
    # the inverted copy of run i carries run i's noise on the same cells
    ci = noisy_copies(d, 3, 0.4 * math.pi, seed=5, invert_axis="x")
    assert np.array_equal(ci[1].phase, inverted(c[1]).phase)


def test_silico_runs_short():
    d = load_design(BLOB)
    sb = simulate_behaviour(d, runs=2, seconds=0.5, sigma=0.4 * math.pi, seed=3)
    assert [r.orientation for r in sb.runs] == ["upright"] * 2 + ["inverted"] * 2
    assert all(r.stable for r in sb.runs)
    assert all(0.0 <= r.contact_fraction <= 1.0 for r in sb.runs)
    r = sb.runs[0]
    assert r.displacement_um == pytest.approx(math.hypot(r.dx_um, r.dy_um))
    assert sb.um_per_m == pytest.approx((850 / 8) / 0.05)
    assert np.allclose(r.xy_um[0], 0.0)
    again = type(sb).from_dict(sb.to_dict())
    assert again.runs[1].displacement_um == pytest.approx(sb.runs[1].displacement_um)


# -- unstable silico runs are left out of test 3, and counted ---------------
def _silico(disp_up, disp_down, unstable=()):
    from pipeline.behaviour.silico import SilicoBehaviour, SilicoRun

    runs = []
    for orient, disps in (("upright", disp_up), ("inverted", disp_down)):
        for i, d in enumerate(disps):
            ok = (orient, i) not in unstable
            runs.append(SilicoRun(run=i, orientation=orient, displacement_um=d if ok else 0.0,
                                  dx_um=d if ok else 0.0, dy_um=0.0, heading_deg=0.0, contact_fraction=0.9,
                                  stable=ok, xy_um=np.zeros((2, 2))))
    return SilicoBehaviour("blob-example", runs, 60.0, 0.4 * math.pi, 0, 1.0)


def test_unstable_silico_pairs_are_excluded_not_scored_as_zero():
    from pipeline.transfer import TransferConfig, behaviour_stats

    up = [100.0 + i for i in range(10)]
    down = [10.0 + 2 * i for i in range(10)]
    bad = {("upright", 2), ("inverted", 5), ("inverted", 7)}
    st, _ = behaviour_stats("blob-example", [], _silico(up, down, bad), TransferConfig())
    t3 = st["tests"][2]
    keep = [i for i in range(10) if i not in (2, 5, 7)]
    ref = displacement_test("ref", [up[i] for i in keep], [down[i] for i in keep])
    assert t3["n"] == 7 and t3["p"] == pytest.approx(ref.p) and t3["statistic"] == ref.statistic
    assert t3["excluded_unstable_pairs"] == 3 and t3["unstable_runs"] == 3
    assert "3 of 10 pairs excluded" in t3["note"]
    # the zeros the simulator recorded for unstable runs would have changed the answer
    zeros = displacement_test("z", [0.0 if ("upright", i) in bad else up[i] for i in range(10)],
                              [0.0 if ("inverted", i) in bad else down[i] for i in range(10)])
    assert zeros.n == 10 and zeros.p != pytest.approx(ref.p)
    assert st["displacement"]["silico_upright_median_um"] == pytest.approx(np.median([u for i, u in enumerate(up)
                                                                                       if i != 2]))


def test_all_stable_silico_runs_exclude_nothing():
    from pipeline.transfer import TransferConfig, behaviour_stats

    st, _ = behaviour_stats("blob-example", [], _silico([5.0, 6.0, 7.0], [1.0, 2.0, 3.5]), TransferConfig())
    t3 = st["tests"][2]
    assert t3["n"] == 3 and t3["excluded_unstable_pairs"] == 0 and "note" not in t3
