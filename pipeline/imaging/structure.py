"""Structural error of a built organism against a design (thesis S9.1,
Fig. S8).

For one picture and one design:

1. autocrop the picture to a 50x50 frame (:mod:`autocrop`);
2. classify its pixels with k-means, k = 3 (:mod:`segment`), then clean
   isolated stray pixels (majority filter; not in the paper);
3. render the design over a grid of perspectives (elevation -40..60 deg,
   azimuth -120..-60 deg, 10 deg steps; in-plane rotation over the whole
   turn, see below), each silhouette stretched onto the same 50x50 frame as
   the crop;
4. per perspective, match the clusters to none/passive/contractile by the
   largest overlap, and measure per tissue the Hausdorff distance between
   the silico and vivo pixel sets in micrometres;
5. structural error = max over the two tissues; keep the perspective with
   the smallest error.

Reported beyond the paper: 2-D IoU per tissue at the best perspective, and
the ranking of several candidate designs for the same picture ("which one
was built?").

In-plane rotation: the paper searched 0..30 deg only, which works for
pictures taken with the organism in one orientation; a picture of the
same organism turned 90 deg then scores several times worse. A lab cannot
orient every organism, so the default grid (:meth:`PoseGrid.all_rotations`)
searches the whole turn (0..350 deg in 10 deg steps, a periodic range with
no edge); the paper's grid is the named preset ``paper``
(:meth:`PoseGrid.paper`). A picture rotated by 90, 180 or 270 deg then
scores within the grid step of the upright one (the same value when the
step divides 90). When the best pose lies on the edge of a range that is
not periodic (elevation, azimuth, a partial rotation range), the score
lists it in ``pose_on_edge``: the true perspective may lie outside the
searched grid, so widen that range.

Mirrored pictures (microscopes with an odd number of mirrors in the light
path flip the picture): a mirror image is not a perspective of the same
body, so it is not matched by default (a mirror-image build of a chiral
design is a real build error). Say ``mirrored: true`` for such a picture in
``metadata.yaml`` and the reader flips it back (exact), or search both
handednesses with ``PoseGrid(mirror=True)`` (``pose_grid: {mirror: true}``)
when it is not known; the search then also tries each render flipped
left-right and reports ``pose["mirrored"]``.

Micrometres: a frame pixel spans ``bbox_w * um_per_px / 50`` along x and
``bbox_h * um_per_px / 50`` along y of the original picture. Without a
picture scale the organism's largest diameter is taken to be the design's
body length (``body_length_um``, 850 um in S7.2, the 8-voxel lattice side).
A tissue present in one picture but not the other has an infinite
Hausdorff distance; it is scored as the frame diagonal (the largest
possible distance) and flagged, so it can never win the grid search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
from scipy import ndimage

from pipeline.design import Design
from pipeline.lattice import BODY_LENGTH_UM
from pipeline.imaging.autocrop import DEFAULT_SIZE, DEFAULT_THRESHOLD, Crop, autocrop
from pipeline.imaging.hausdorff import Hausdorff, hausdorff, pixel_points
from pipeline.imaging.render import exposed_faces, projected_extent, render
from pipeline.imaging.segment import (CONTRACTILE, PASSIVE, allowed_permutations, clean_clusters,
                                      colour_roles, kmeans_clusters, match_labels)

TISSUES = {PASSIVE: "passive", CONTRACTILE: "contractile"}


FULL_TURN = 360.0


@dataclass(frozen=True)
class PoseGrid:
    """Perspectives searched (S9.1), degrees, inclusive ranges; a range that
    spans a whole turn (``hi - lo >= 360``) is periodic: its values are
    ``lo + k * step`` below ``lo + 360`` and it has no edge. ``mirror``
    also tries every render flipped left-right (module docstring)."""

    elevation: tuple[float, float] = (-40.0, 60.0)
    azimuth: tuple[float, float] = (-120.0, -60.0)
    rotation: tuple[float, float] = (0.0, FULL_TURN)
    step: float = 10.0
    mirror: bool = False

    @classmethod
    def all_rotations(cls) -> "PoseGrid":
        """The default: the paper's elevations and azimuths, every in-plane rotation."""
        return cls()

    @classmethod
    def paper(cls) -> "PoseGrid":
        """The grid as published (S9.1): in-plane rotation 0..30 deg only."""
        return cls(rotation=(0.0, 30.0))

    @classmethod
    def from_dict(cls, d: dict | str | None) -> "PoseGrid":
        """From a preset name (``all-rotations``, ``paper``) or a mapping of
        ``preset``, ``elevation``/``azimuth``/``rotation`` ([low, high]),
        ``step`` and ``mirror``; keys override the preset."""
        if isinstance(d, str):
            d = {"preset": d}
        d = dict(d or {})
        unknown = sorted(set(d) - {"preset", "elevation", "azimuth", "rotation", "step", "mirror"})
        if unknown:
            raise ValueError(f"pose grid: unknown key {unknown[0]!r} (preset, elevation, azimuth, rotation, "
                             "step, mirror)")
        preset = d.pop("preset", "all-rotations")
        if preset not in POSE_GRID_PRESETS:
            raise ValueError(f"pose grid: preset must be one of {', '.join(POSE_GRID_PRESETS)}, got {preset!r}")
        base = POSE_GRID_PRESETS[preset]()
        kw: dict = {}
        for k in ("elevation", "azimuth", "rotation"):
            if k in d:
                v = d[k]
                if not (isinstance(v, (list, tuple)) and len(v) == 2
                        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                    raise ValueError(f"pose grid: '{k}' must be [low, high] in degrees, got {v!r}")
                if float(v[1]) < float(v[0]):
                    raise ValueError(f"pose grid: '{k}' must have low <= high, got {v!r}")
                kw[k] = (float(v[0]), float(v[1]))
        if "step" in d:
            if isinstance(d["step"], bool) or not isinstance(d["step"], (int, float)) or float(d["step"]) <= 0:
                raise ValueError(f"pose grid: 'step' must be a number > 0, got {d['step']!r}")
            kw["step"] = float(d["step"])
        if "mirror" in d:
            if not isinstance(d["mirror"], bool):
                raise ValueError(f"pose grid: 'mirror' must be true or false, got {d['mirror']!r}")
            kw["mirror"] = d["mirror"]
        return replace(base, **kw)

    @staticmethod
    def periodic(lo_hi: tuple[float, float]) -> bool:
        return lo_hi[1] - lo_hi[0] >= FULL_TURN - 1e-9

    def _range(self, lo_hi: tuple[float, float]) -> np.ndarray:
        lo, hi = lo_hi
        if self.periodic(lo_hi):
            n = int(math.ceil(FULL_TURN / self.step - 1e-9))
            return lo + self.step * np.arange(n)
        n = int(math.floor((hi - lo) / self.step + 1e-9)) + 1
        return lo + self.step * np.arange(max(n, 1))

    def poses(self) -> list[tuple[float, float, float]]:
        """(elevation, azimuth, rotation) of every rendered perspective."""
        return [(float(e), float(a), float(r)) for e in self._range(self.elevation)
                for a in self._range(self.azimuth) for r in self._range(self.rotation)]

    def on_edge(self, pose: dict[str, float]) -> list[str]:
        """The ranges whose first or last searched value the pose sits on
        (periodic and single-valued ranges have no edge), e.g.
        ``["azimuth -60 (high end of -120..-60)"]``."""
        out = []
        for name in ("elevation", "azimuth", "rotation"):
            lo_hi = getattr(self, name)
            vals = self._range(lo_hi)
            if self.periodic(lo_hi) or len(vals) < 2:
                continue
            v = float(pose[name])
            for end, ref in (("low", vals[0]), ("high", vals[-1])):
                if abs(v - ref) < 1e-6:
                    out.append(f"{name} {v:g} ({end} end of {lo_hi[0]:g}..{lo_hi[1]:g})")
        return out


POSE_GRID_PRESETS = {"all-rotations": PoseGrid.all_rotations, "paper": PoseGrid.paper}


@dataclass
class DesignViews:
    """A design rendered at every perspective of a grid, 50x50 each."""

    design_id: str
    poses: list[tuple[float, float, float]]
    labels: np.ndarray           # (P, size, size) int8
    length_voxels: float         # body length in voxels
    grid: PoseGrid = PoseGrid()
    mirrored: np.ndarray | None = None   # (P,) bool: render flipped left-right

    def pose_dict(self, p: int) -> dict:
        e, a, r = self.poses[p]
        d: dict = {"elevation": e, "azimuth": a, "rotation": r}
        if self.grid.mirror:
            d["mirrored"] = bool(self.mirrored[p]) if self.mirrored is not None else False
        return d


def render_views(design: Design, grid: PoseGrid = PoseGrid(), size: int = DEFAULT_SIZE) -> DesignViews:
    """Render ``design`` at every pose of ``grid`` (bbox-fitted frames);
    with ``grid.mirror`` every render is also kept flipped left-right (a
    mirror image, not a perspective: no extra rendering)."""
    faces = exposed_faces(design.body)
    poses = grid.poses()
    labels = np.stack([render(design.body, e, a, r, size=(size, size), fit="bbox", faces=faces).labels
                       for e, a, r in poses])
    mirrored = np.zeros(len(poses), bool)
    if grid.mirror:
        labels = np.concatenate([labels, labels[:, :, ::-1]])
        poses = poses + poses
        mirrored = np.r_[mirrored, np.ones(len(mirrored), bool)]
    return DesignViews(design.id, poses, np.ascontiguousarray(labels), projected_extent(design.body), grid, mirrored)


@dataclass
class VivoPicture:
    """A photographed organism, cropped and classified once for all designs."""

    crop: Crop
    clusters: np.ndarray         # (size, size) arbitrary k-means ids
    allowed: list[tuple[int, ...]] | None = None   # mappings the colours allow


def prepare_picture(image: np.ndarray, *, threshold: float = DEFAULT_THRESHOLD,
                    size: int = DEFAULT_SIZE, seed: int = 0, use_colour: bool = True) -> VivoPicture:
    """Autocrop + k-means once per picture; ``use_colour`` applies the
    composite's channel convention to the label matching (segment.py)."""
    crop = autocrop(image, threshold=threshold, size=size)
    clusters = clean_clusters(kmeans_clusters(crop.rgb, crop.mask, k=3, seed=seed))
    allowed = allowed_permutations(colour_roles(crop.rgb, clusters, crop.mask)) if use_colour else None
    return VivoPicture(crop, clusters, allowed)


@dataclass
class StructureScore:
    """Best perspective of one design for one picture (S9.1)."""

    design: str
    structural_error_um: float
    error_fraction: float
    pose: dict[str, float]
    hausdorff_um: dict[str, float]
    iou: dict[str, float]
    missing_tissue: list[str]
    um_per_px: float
    scale_source: str
    diameter_um: float
    concavity_px: int = 0            # silico concavity (hull minus silhouette), frame px
    concavity_fill: float | None = None   # share of it covered by tissue in vivo
    contractile_share: dict[str, float] = field(default_factory=dict)   # vivo / silico
    pose_on_edge: list[str] = field(default_factory=list)   # searched ranges the best pose ends (PoseGrid.on_edge)
    # for the overlay picture
    vivo_labels: np.ndarray = field(repr=False, default=None)   # type: ignore[assignment]
    silico_labels: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    worst: dict[str, tuple] = field(repr=False, default_factory=dict)
    frame_um_per_px: tuple[float, float] = (1.0, 1.0)

    def to_dict(self) -> dict:
        return {"design": self.design, "structural_error_um": round(self.structural_error_um, 3),
                "error_fraction": round(self.error_fraction, 5), "pose": self.pose,
                "hausdorff_um": {k: round(v, 3) for k, v in self.hausdorff_um.items()},
                "iou": {k: round(v, 5) for k, v in self.iou.items()},
                "missing_tissue": self.missing_tissue, "um_per_px": round(self.um_per_px, 6),
                "scale_source": self.scale_source, "diameter_um": round(self.diameter_um, 3),
                "concavity_px": self.concavity_px,
                "concavity_fill": None if self.concavity_fill is None else round(self.concavity_fill, 5),
                "contractile_share": {k: round(v, 5) for k, v in self.contractile_share.items()},
                "pose_on_edge": list(self.pose_on_edge)}


def concavity(silhouette: np.ndarray) -> np.ndarray:
    """Pixels inside the convex hull of a silhouette but not in it (the
    design's concavities as seen from this perspective)."""
    import cv2

    ys, xs = np.nonzero(silhouette)
    out = np.zeros(silhouette.shape, np.uint8)
    if len(xs) < 3:
        return out.astype(bool)
    hull = cv2.convexHull(np.stack([xs, ys], -1).astype(np.int32))
    cv2.fillConvexPoly(out, hull, 1)
    return out.astype(bool) & ~np.asarray(silhouette, bool)


def _share(labels: np.ndarray) -> float:
    n = np.count_nonzero(labels > 0)
    return float(np.count_nonzero(labels == CONTRACTILE) / n) if n else 0.0


def score_views(pic: VivoPicture, views: DesignViews, *, um_per_px: float | None = None,
                body_length_um: float = BODY_LENGTH_UM) -> StructureScore:
    """Grid search for the perspective with the smallest structural error."""
    crop = pic.crop
    size = crop.mask.shape[0]
    _, _, bw, bh = crop.bbox
    if um_per_px is not None and um_per_px > 0:
        scale, source = float(um_per_px), "picture"
    else:
        # organism diameter (px) ~ design body length (um)
        scale, source = body_length_um / max(crop.feret_px, 1e-9), "design body length"
    sx, sy = bw * scale / size, bh * scale / size
    diag = math.hypot(size * sx, size * sy)
    # Grid search with exact Euclidean distance transforms: the distance
    # from a pixel centre to the nearest pixel centre of a set is what
    # directed_hausdorff computes on the same points, so the search ranks
    # poses exactly as hausdorff.py would; the winner is then re-measured
    # with hausdorff.py, which also returns the worst-matching points.
    sampling = (sy, sx)
    cl = pic.clusters
    cl_mask = [cl == c for c in range(3)]
    cl_edt = [ndimage.distance_transform_edt(~m, sampling=sampling) if m.any() else None for m in cl_mask]
    best: tuple[float, int] | None = None
    for p, sil in enumerate(views.labels):
        _, perm = match_labels(cl, sil, pic.allowed)
        # cheap half first: silico -> vivo distances come from the vivo
        # clusters' transforms computed once per picture; the vivo -> silico
        # half needs a transform of this pose's silhouette, so it is only
        # computed while the pose can still beat the best one
        parts = []
        err = 0.0
        for t in TISSUES:
            cs = [c for c in range(3) if perm[c] == t]
            v = cl_mask[cs[0]] if cs else np.zeros_like(sil, bool)
            smask = sil == t
            has_v, has_s = bool(v.any()), bool(smask.any())
            if not has_v and not has_s:
                h = 0.0
            elif not has_v or not has_s:
                h = diag
            else:
                h = min(float(cl_edt[cs[0]][smask].max()), diag)
                parts.append((smask, v))
            err = max(err, h)
        if best is not None and err >= best[0] - 1e-9:
            continue
        for smask, v in parts:
            bwd = float(ndimage.distance_transform_edt(~smask, sampling=sampling)[v].max())
            err = max(err, min(bwd, diag))
            if best is not None and err >= best[0] - 1e-9:
                break
        if best is None or err < best[0] - 1e-9:
            best = (err, p)
    assert best is not None
    p = best[1]
    vivo, _ = match_labels(cl, views.labels[p], pic.allowed)
    hd: dict[int, Hausdorff] = {}
    for t in TISSUES:
        hd[t] = hausdorff(pixel_points(views.labels[p] == t, (sx, sy)), pixel_points(vivo == t, (sx, sy)))
    err = max(min(h.distance, diag) for h in hd.values())
    sil = views.labels[p]
    iou = {}
    for t, name in TISSUES.items():
        a, b = vivo == t, sil == t
        u = np.count_nonzero(a | b)
        iou[name] = float(np.count_nonzero(a & b) / u) if u else 1.0
    pose = views.pose_dict(p)
    diameter = crop.feret_px * scale
    conc = concavity(sil > 0)
    n_conc = int(np.count_nonzero(conc))
    fill = float(np.count_nonzero(conc & (vivo > 0)) / n_conc) if n_conc else None
    return StructureScore(
        design=views.design_id, structural_error_um=float(err),
        error_fraction=float(err / diameter) if diameter > 0 else math.nan,
        pose=pose, pose_on_edge=views.grid.on_edge(pose),
        hausdorff_um={TISSUES[t]: float(min(h.distance, diag)) for t, h in hd.items()},
        iou=iou, missing_tissue=[TISSUES[t] for t, h in hd.items() if math.isinf(h.distance)],
        um_per_px=scale, scale_source=source, diameter_um=float(diameter),
        concavity_px=n_conc, concavity_fill=fill,
        contractile_share={"vivo": _share(vivo), "silico": _share(sil)},
        vivo_labels=vivo, silico_labels=sil,
        worst={TISSUES[t]: h.worst for t, h in hd.items() if h.worst is not None},
        frame_um_per_px=(sx, sy))


def score_picture(image: np.ndarray, designs: Sequence[Design], *, um_per_px: float | None = None,
                  grid: PoseGrid = PoseGrid(), body_length_um: float = BODY_LENGTH_UM,
                  threshold: float = DEFAULT_THRESHOLD, size: int = DEFAULT_SIZE, seed: int = 0,
                  use_colour: bool = True, cache: dict | None = None) -> tuple[VivoPicture, list[StructureScore]]:
    """Score one picture against candidate designs, best (smallest error)
    first. ``cache`` (dict) keeps rendered views between pictures."""
    pic = prepare_picture(image, threshold=threshold, size=size, seed=seed, use_colour=use_colour)
    scores = []
    for d in designs:
        key = (d.id, d.body.tobytes(), d.body.shape, grid, size)   # grid is frozen: hashable
        views = cache.get(key) if cache is not None else None
        if views is None:
            views = render_views(d, grid, size)
            if cache is not None:
                cache[key] = views
        scores.append(score_views(pic, views, um_per_px=um_per_px, body_length_um=body_length_um))
    scores.sort(key=lambda s: (s.structural_error_um, s.design))
    return pic, scores


# -- overlay picture (docs/architecture.md: "image overlays with the Hausdorff worst points")
_TISSUE_RGB = np.array([[0, 0, 0], [0.15, 0.85, 0.3], [0.9, 0.15, 0.15]])


def save_overlay(path, pic: VivoPicture, score: StructureScore, title: str = "") -> None:
    """Three panels: the crop, the vivo classification with the silico
    outline, the silico render; the worst-matching pair per tissue (the
    points that set its Hausdorff distance) is marked in each panel."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import ndimage

    from pipeline.io import atomic_path

    sx, sy = score.frame_um_per_px
    fig, axes = plt.subplots(1, 3, figsize=(9, 3.4), dpi=100)
    panels = [(np.clip(pic.crop.rgb / max(float(pic.crop.rgb.max()), 1e-6), 0, 1), "vivo (autocropped)"),
              (_TISSUE_RGB[score.vivo_labels], "vivo k-means (matched)"),
              (_TISSUE_RGB[score.silico_labels], "silico, best pose")]
    edge = (score.silico_labels > 0) & ~ndimage.binary_erosion(score.silico_labels > 0)
    for ax, (img, name) in zip(axes, panels):
        ax.imshow(img, interpolation="nearest")
        ax.set_title(name, fontsize=9)
        ax.set_xticks([]), ax.set_yticks([])
    yy, xx = np.nonzero(edge)
    axes[1].plot(xx, yy, ",", color="white")
    for tname, pair in score.worst.items():
        (s_x, s_y), (v_x, v_y) = pair
        col = "yellow" if tname == "passive" else "cyan"
        px = [s_x / sx - 0.5, v_x / sx - 0.5]
        py = [s_y / sy - 0.5, v_y / sy - 0.5]
        for ax in axes:
            ax.plot(px, py, "-", color=col, lw=1.2)
            ax.plot(px[0], py[0], "s", mfc="none", mec=col, ms=7)
            ax.plot(px[1], py[1], "o", mfc="none", mec=col, ms=7)
        axes[2].text(1, 3 if tname == "passive" else 7,
                     f"{tname}: {score.hausdorff_um[tname]:.0f} um", color=col, fontsize=7)
    pose = score.pose
    fig.suptitle((title + "\n" if title else "") +
                 f"design {score.design}: structural error {score.structural_error_um:.0f} um "
                 f"({100 * score.error_fraction:.0f}% of diameter), pose e={pose['elevation']:.0f} "
                 f"a={pose['azimuth']:.0f} r={pose['rotation']:.0f}{' mirrored' if pose.get('mirrored') else ''}"
                 "  (square = silico, circle = vivo)",
                 fontsize=8)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    plt.close(fig)
