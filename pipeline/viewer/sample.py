"""A small, hand-made results directory for trying and testing the viewer.

:func:`write_sample_results` writes one design cycle in the results layout of docs/architecture.md
with three hand-made designs, a robustness table, a Fig. S4-style build
filter table (S7.2), synthetic trajectories (a rigid glide plus a breathing
wobble: NOT simulator output; it only exercises the replay), a broken design
file and lab score tables (S9). Everything is deterministic.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE, Design, make_design
from pipeline.filters.build_record import BuildRecord, set_build_record
from pipeline.io import write_csv_atomic, write_text_atomic
from pipeline.lattice import VOXEL_UM

VOXEL = 0.05  # m, water preset (S6)


def sample_designs() -> list[Design]:
    """Three small designs: a passive slab with a red core (passes B1-B3 in
    the sample table), a half-red bar (fails B3) and a notched block (fails B2)."""
    a = np.full((5, 4, 3), PASSIVE, np.int8)
    a[2:5, 1:3, 1] = CONTRACTILE  # cardiac core reaching the front (+x) face
    ph_a = np.zeros(a.shape)
    ph_a[..., :] = np.linspace(-math.pi / 2, math.pi / 2, 5)[:, None, None]
    b = np.full((6, 2, 2), PASSIVE, np.int8)
    b[:3] = CONTRACTILE
    c = np.full((4, 4, 3), PASSIVE, np.int8)
    c[1:3, :, 2] = 0  # a 2-wide notch on top
    c[0, 0, 0] = CONTRACTILE
    c[3, 3, 0] = CONTRACTILE
    return [make_design(a, ph_a, id="c1-r007", provenance={"cycle": 1, "run": 7, "seed": 7}),
            make_design(b, np.full(b.shape, 0.5), id="c1-r003", provenance={"cycle": 1, "run": 3, "seed": 3}),
            make_design(c, None, id="c1-r011", provenance={"cycle": 1, "run": 11, "seed": 11})]


def synthetic_trajectory(design: Design, seconds: float = 2.0, rate: float = 30.0,
                         velocity: tuple[float, float] = (0.05, 0.02), body: np.ndarray | None = None,
                         seed: int = 0) -> dict[str, np.ndarray]:
    """t, com, pos (metres, body order) of a rigid glide with a small
    per-voxel wobble; the first frame sits exactly on the lattice."""
    body = design.body if body is None else body
    rng = np.random.default_rng(seed)
    rest = (np.argwhere(body > 0) + 0.5) * VOXEL
    rest[:, 2] -= rest[:, 2].min() - VOXEL / 2  # lowest voxel on the floor
    t = np.arange(int(seconds * rate) + 1) / rate
    shift = np.zeros((len(t), 1, 3))
    shift[:, 0, 0] = velocity[0] * t
    shift[:, 0, 1] = velocity[1] * t
    wob = 0.08 * VOXEL * np.sin(2 * math.pi * 2.0 * t)[:, None, None] * rng.uniform(-1, 1, (1, len(rest), 3))
    wob[0] = 0.0
    pos = rest[None] + shift + wob
    return {"t": t, "com": pos.mean(axis=1), "pos": pos.astype(np.float32)}


def write_sample_results(root: str | Path, broken: bool = True, lab: bool = True,
                         lab_root: str | Path | None = None, fallback: bool = False) -> Path:
    """Write the sample cycle under ``root`` (and, with ``lab``, one organism
    under ``lab_root``, default ``lab_data`` beside ``root``); return ``root``.

    With ``fallback`` the cycle has no design that passes B1-B3 (c1-r007 is
    left out) and the build filter's ``fallback: top`` passed the best-ranked
    one, c1-r003 (fails B3), on to the lab (S7.2); no lab data then."""
    from pipeline.viewer.scene import invert_body

    root = Path(root)
    cyc = root / "cycle1"
    designs = sample_designs()
    if fallback:
        return _write_fallback_cycle(cyc, designs[1:], broken)
    for d in designs:
        run = d.provenance["run"]
        d.save(cyc / "generator" / f"run{run}" / "champion.design.json")
        d.save(cyc / "champions" / "designs" / f"{d.id}.design.json")
    if broken:
        write_text_atomic(cyc / "champions" / "designs" / "c1-r099.design.json", '{"format": "xenoloop.design/1", "id": ')
    write_csv_atomic(cyc / "robustness" / "robustness.csv", ["id", "run", "mean", "median", "std", "rank"],
                     [["c1-r003", 3, 0.31, 0.30, 0.05, 1], ["c1-r011", 11, 0.22, 0.21, 0.04, 2],
                      ["c1-r007", 7, 0.20, 0.19, 0.03, 3]])
    write_csv_atomic(cyc / "build_filter" / "build_filter.csv",
                     ["rank", "id", "run", "B1", "B2", "B3", "reason", "rotation", "selected"],
                     [[1, "c1-r003", 3, "pass", "pass", "fail", "B3: 50.0 % passive (needs > 50 %)", "", "false"],
                      [2, "c1-r011", 11, "pass", "fail", "pass", "B2: 1-voxel gap at x=1..2, y=0, z=2", "", "false"],
                      [3, "c1-r007", 7, "pass", "pass", "pass", "", "[[1,0,0],[0,1,0],[0,0,1]]", "true"]])
    sel = designs[0]
    sel.save(cyc / "build_filter" / "selected" / f"{sel.id}.design.json")
    tdir = cyc / "viewer" / "trajectories"
    for d in designs:
        tr = synthetic_trajectory(d)
        _save_npz(tdir / f"{d.id}.trajectory.npz", **tr)
    inv = invert_body(sel.body)
    _save_npz(tdir / f"{sel.id}.inverted.trajectory.npz",
              **synthetic_trajectory(sel, body=inv, velocity=(0.01, -0.01), seed=1))
    for k in range(3):
        ang = 0.3 * (k - 1)
        _save_npz(tdir / f"{sel.id}.noisy{k:02d}.trajectory.npz",
                  **synthetic_trajectory(sel, velocity=(0.05 * math.cos(ang), 0.05 * math.sin(ang)), seed=10 + k))
    if lab:
        trx = cyc / "transfer"
        write_csv_atomic(trx / "structure.csv",
                         ["organism", "image", "design", "structural_error_um", "error_fraction"],
                         [["org1", "org1_dorsal.png", sel.id, 312.5, 0.37]])
        track = trx / "tracks" / "org1_upright.csv"
        t = np.arange(0, 61, 5.0)
        write_csv_atomic(track, ["t", "x_um", "y_um"], [[f"{x:g}", f"{30 * x:.1f}", f"{8 * x:.1f}"] for x in t])
        write_csv_atomic(trx / "behaviour.csv", ["organism", "design", "orientation", "displacement_um", "track"],
                         [["org1", sel.id, "upright", 1850.0, "tracks/org1_upright.csv"]])
        # the transfer check's noisy runs (S9.1), as pipeline/transfer/behaviour.py stores them
        um_per_m = VOXEL_UM / VOXEL
        runs = []
        for k, orient in enumerate(["upright", "upright", "inverted", "inverted"]):
            ang = (0.2 * k) if orient == "upright" else (math.pi / 2 + 0.2 * k)
            tt = np.linspace(0, 60, 13)
            xy = np.column_stack([np.cos(ang) * 15 * tt, np.sin(ang) * 15 * tt])
            runs.append({"run": k % 2, "orientation": orient, "displacement_um": float(15 * 60),
                         "dx_um": float(xy[-1, 0]), "dy_um": float(xy[-1, 1]), "heading_deg": math.degrees(ang),
                         "contact_fraction": 0.9, "stable": True, "xy_um": np.round(xy, 3).tolist()})
        import json
        write_text_atomic(trx / "silico" / f"{sel.id}.json",
                          json.dumps({"design": sel.id, "seconds": 60.0, "sigma": 0.4 * math.pi, "seed": 1,
                                      "um_per_m": um_per_m, "runs": runs}))
        # the same organism as the lab delivers it (lab_data/README.md): an
        # inverted track filmed with the body's +x axis pointing along +y
        org = Path(lab_root) if lab_root is not None else root.parent / "lab_data"
        org = org / "cycle1" / "org2"
        write_text_atomic(org / "metadata.yaml",
                          "format: xenoloop.lab_data/1\ndesign_id: c1-r007\ncycle: 1\norganism: org2\n"
                          "date: '2026-01-01'\nnotes: synthetic sample for the viewer tests\ntracks:\n"
                          "  - {file: tracks/org2_inverted_run01.csv, orientation: inverted, fps: 30,"
                          " units: um, body_axis_deg: 90}\n")
        write_csv_atomic(org / "tracks" / "org2_inverted_run01.csv", ["t_s", "x_um", "y_um"],
                         [[f"{x:g}", "0.0", f"{20 * x:.1f}"] for x in t])
    return root


def _write_fallback_cycle(cyc: Path, designs: list[Design], broken: bool) -> Path:
    """The ``fallback`` sample: c1-r003 (fails B3) and c1-r011 (fails B2);
    c1-r003 is passed on anyway, its selected copy records what it fails
    (``extra.build.forced``, as :func:`pipeline.filters.build_filter.forced_copy` writes it)."""
    for d in designs:
        run = d.provenance["run"]
        d.save(cyc / "generator" / f"run{run}" / "champion.design.json")
        d.save(cyc / "champions" / "designs" / f"{d.id}.design.json")
        _save_npz(cyc / "viewer" / "trajectories" / f"{d.id}.trajectory.npz", **synthetic_trajectory(d))
    if broken:
        write_text_atomic(cyc / "champions" / "designs" / "c1-r099.design.json", '{"format": "xenoloop.design/1", "id": ')
    write_csv_atomic(cyc / "robustness" / "robustness.csv", ["id", "run", "mean", "median", "std", "rank"],
                     [["c1-r003", 3, 0.31, 0.30, 0.05, 1], ["c1-r011", 11, 0.22, 0.21, 0.04, 2]])
    reason = "B3: 50.0 % passive (needs > 50 %)"
    write_csv_atomic(cyc / "build_filter" / "build_filter.csv",
                     ["rank", "id", "run", "B1", "B2", "B3", "failed", "reason", "b1_rotation", "selected"],
                     [[1, "c1-r003", 3, "pass", "pass", "fail", "B3", reason, "", "fallback"],
                      [2, "c1-r011", 11, "pass", "fail", "pass", "B2", "B2: 1-voxel gap at x=1..2, y=0, z=2",
                       "", "no"]])
    forced = designs[0].with_body(designs[0].body, designs[0].phase)
    set_build_record(forced, BuildRecord(rotation=((1, 0, 0), (0, 1, 0), (0, 0, 1)), source_id=designs[0].id,
                                         up="+z", forced=("B3",), forced_reason=reason))
    forced.save(cyc / "build_filter" / "selected" / f"{designs[0].id}.design.json")
    return cyc.parent


def _save_npz(path: Path, **arrays: np.ndarray) -> None:
    from pipeline.io import atomic_path

    with atomic_path(path, suffix=".npz") as tmp:
        np.savez_compressed(tmp, **arrays)
