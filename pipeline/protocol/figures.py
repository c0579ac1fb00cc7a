"""Pictures for the protocol (thesis Fig. 7.1 colours: passive cyan, contractile red).

Drawn with matplotlib (Agg) into PNG files that the PDF places; PNG metadata
is stripped so the same plan gives the same bytes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from pipeline.design import CONTRACTILE, PASSIVE  # noqa: E402
from pipeline.protocol.layering import Band  # noqa: E402
from pipeline.protocol.shaping import Landmarks, ShapingPlan  # noqa: E402

PASSIVE_RGB = "#22c3b5"      # cyan/green epidermis
CONTRACTILE_RGB = "#e0312b"  # red cardiac tissue
EMPTY_RGB = "#ffffff"
TISSUE_CMAP = ListedColormap([EMPTY_RGB, PASSIVE_RGB, CONTRACTILE_RGB])
_SAVE = {"dpi": 150, "metadata": {"Software": None}, "bbox_inches": "tight", "pad_inches": 0.05}
plt.rcParams.update({"font.size": 8, "font.family": "DejaVu Sans", "svg.hashsalt": "xenoloop"})


def _um_ticks(ax, shape: tuple, um_per_voxel: float | None) -> None:
    """Axis ticks of a voxel plot in µm (or voxels when no scale is known)."""
    names = ("x", "y", "z (dorsal ↑)")
    setters = ((ax.set_xticks, ax.set_xticklabels, ax.set_xlabel), (ax.set_yticks, ax.set_yticklabels, ax.set_ylabel),
               (ax.set_zticks, ax.set_zticklabels, ax.set_zlabel))
    for a, (ticks, labels, label) in enumerate(setters):
        n = shape[a]
        t = np.arange(0, n + 1, max(1, int(np.ceil(n / 4))))
        ticks(t)
        if um_per_voxel is None:
            labels([str(int(v)) for v in t], fontsize=7)
            label(f"{names[a]} [voxels]", fontsize=8, labelpad=2)
        else:
            labels([f"{v * um_per_voxel:.0f}" for v in t], fontsize=7)
            label(f"{names[a]} [µm]", fontsize=8, labelpad=2)
    ax.tick_params(pad=0)


def render_design(body: np.ndarray, path: Path, um_per_voxel: float | None = None,
                  elev: float = 28, azim: float = -58) -> Path:
    """3-D voxel pictures of the design in build orientation (z up = dorsal):
    left opaque, right with the passive tissue translucent so that cardiac
    tissue inside the body shows."""
    b = np.asarray(body)
    fig = plt.figure(figsize=(7.5, 3.7))
    for i, (alpha, title) in enumerate(((1.0, "design"), (0.12, "cardiac tissue inside (epidermis translucent)"))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        if alpha == 1.0:
            colours = np.empty(b.shape, dtype=object)
            colours[b == PASSIVE] = PASSIVE_RGB
            colours[b == CONTRACTILE] = CONTRACTILE_RGB
            ax.voxels(b > 0, facecolors=colours, edgecolor="#333333", linewidth=0.3)
        else:  # separate calls so the faces between tissues are drawn too
            if (b == CONTRACTILE).any():
                ax.voxels(b == CONTRACTILE, facecolors=CONTRACTILE_RGB, edgecolor="#5a0f0c", linewidth=0.3)
            if (b == PASSIVE).any():
                ax.voxels(b == PASSIVE, facecolors=matplotlib.colors.to_rgba(PASSIVE_RGB, alpha),
                          edgecolor=(0.2, 0.2, 0.2, 0.12), linewidth=0.3)
        ax.view_init(elev=elev, azim=azim)
        ax.set_box_aspect(b.shape)
        _um_ticks(ax, b.shape, um_per_voxel)
        ax.set_title(title, fontsize=9)
    fig.legend(handles=[Patch(color=PASSIVE_RGB, label="passive (epidermis)"),
                        Patch(color=CONTRACTILE_RGB, label="contractile (cardiac)")],
               loc="upper center", bbox_to_anchor=(0.5, 0.04), ncol=2, frameon=False, fontsize=8.5)
    fig.savefig(path, **_SAVE)
    plt.close(fig)
    return Path(path)


#: layer and slice maps: columns per row and the width of one map [inches]
#: (3 x 2.3 in = 175 mm: placed at that width, the text prints at its
#: nominal size, 7-8 pt, readable at 100 % zoom)
MAP_COLUMNS, MAP_WIDTH_IN = 3, 2.3


def tissue_legend() -> list[Patch]:
    """Legend of the tissue maps, "no tissue" included."""
    return [Patch(facecolor=PASSIVE_RGB, edgecolor="#444444", label="epidermis (passive)"),
            Patch(facecolor=CONTRACTILE_RGB, edgecolor="#444444", label="cardiac (contractile)"),
            Patch(facecolor=EMPTY_RGB, edgecolor="#444444", label="no tissue")]


def band_maps(bands: Sequence[Band], um_per_voxel: float, path: Path,
              labels: Sequence[str], ncols: int = MAP_COLUMNS) -> Path:
    """Top-view maps (seen from dorsal; x right, y up) of bands or slices,
    with a legend for epidermis, cardiac tissue and no tissue."""
    n = len(bands)
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(MAP_WIDTH_IN * ncols, 2.35 * nrows + 0.35), squeeze=False)
    h = float(um_per_voxel)
    for i, ax in enumerate(axes.ravel()):
        if i >= n:
            ax.axis("off")
            continue
        m = bands[i].map
        ax.imshow(m.T, origin="lower", cmap=TISSUE_CMAP, vmin=0, vmax=2, interpolation="nearest",
                  extent=(0, m.shape[0] * h, 0, m.shape[1] * h))
        ax.set_xticks(np.arange(m.shape[0] + 1) * h, minor=True)
        ax.set_yticks(np.arange(m.shape[1] + 1) * h, minor=True)
        ax.grid(which="minor", color="#444444", lw=0.3, alpha=0.6)
        ax.tick_params(which="minor", length=0)
        ax.set_title(labels[i], fontsize=7.5)
        ax.tick_params(labelsize=7, length=2)
        ax.set_xlabel("x [µm]", fontsize=7.5, labelpad=1)
        ax.set_ylabel("y [µm]", fontsize=7.5, labelpad=1)
    fig.legend(handles=tissue_legend(), loc="lower center", ncol=3, frameon=False, fontsize=8,
               bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(pad=0.4, rect=(0, 0.35 / (2.35 * nrows + 0.35), 1, 1))
    fig.savefig(path, **_SAVE)
    plt.close(fig)
    return Path(path)


CUT_RGB = "#f08c00"          # tissue this cut removes
VOID_RGB = "#e8d36a"         # enclosed void: no cut reaches it, it stays
CUT_PICTURE_IN = (5.4, 2.6)  # size of a cut's two-view figure [inches]
LATER_RGB = "#c8c8c8"        # tissue later cuts remove
#: the two views per cut: top (from dorsal) and the side view across the cut's approach
_VIEW_AXES = {"top": (2, +1, 0, 1, "seen from dorsal", "x [µm]", "y [µm]"),
              "front": (1, -1, 0, 2, "seen from -y", "x [µm]", "z [µm]"),
              "side": (0, +1, 1, 2, "seen from +x", "y [µm]", "z [µm]")}


def cut_views_of(cut_axis: int) -> tuple[str, str]:
    """Top view plus the side section that shows the cut's depth best."""
    return ("top", "side") if cut_axis == 1 else ("top", "front")


def _nearest(vol: np.ndarray, ax: int, sg: int) -> np.ndarray:
    v = np.moveaxis(vol, ax, -1)
    if sg > 0:
        v = v[..., ::-1]
    has = v != 0
    val = np.take_along_axis(v, np.argmax(has, axis=-1)[..., None], -1)[..., 0]
    return np.where(has.any(-1), val, 0)


def _outline(ax, m: np.ndarray, ext: tuple, cell: float, **kw) -> None:
    """Draw the pixel-exact boundary of a 2-D mask (image axes: m[i, j] is
    column i, row j) as line segments."""
    from matplotlib.collections import LineCollection
    p = np.pad(np.asarray(m, bool), 1)
    x0, y0 = ext[0] - cell, ext[2] - cell
    segs = []
    vx = np.argwhere(p[1:, :] != p[:-1, :])          # boundary between columns i and i+1
    for i, j in vx:
        x = x0 + (i + 1) * cell
        segs.append([(x, y0 + j * cell), (x, y0 + (j + 1) * cell)])
    hy = np.argwhere(p[:, 1:] != p[:, :-1])          # boundary between rows j and j+1
    for i, j in hy:
        y = y0 + (j + 1) * cell
        segs.append([(x0 + i * cell, y), (x0 + (i + 1) * cell, y)])
    if segs:
        ax.add_collection(LineCollection(segs, colors=kw.get("color"), linewidths=kw.get("lw", 0.8),
                                         linestyles=kw.get("ls", "-")))


def cut_picture(plan: ShapingPlan, number: int, path: Path, lm: Landmarks | None = None) -> Path:
    """One cut in two views (thesis Fig. S6 D). Left: seen from dorsal, the
    tissue as it lies before this cut (nearest tissue to the eye). Right: a
    section through the cut's centre, across its approach. Colours: cyan /
    red = tissue the design keeps (epidermis / cardiac), orange = tissue THIS
    cut removes (its whole extent is also hatched in the left view), grey =
    tissue later cuts remove, white = gone; dotted = the aggregate before
    shaping, black = the design's outline. Axes in µm from the aggregate
    centre; + marks the centre, the arrow +x, the circle the cardiac patch."""
    agg = plan.aggregate
    cell = agg.cell_um
    cut = plan.cuts[number - 1]
    done = np.zeros(agg.mask.shape, bool)
    for c in plan.cuts[:number - 1]:
        done |= c.mask
    voids = np.zeros(agg.mask.shape, bool)
    for c in plan.cuts:
        if c.stage == "enclosed":
            voids |= c.mask
    later = agg.mask & ~agg.design & ~done & ~cut.mask & ~voids
    # codes: 1 passive, 2 contractile, 3 later removal, 4 this cut, 5 enclosed void (stays)
    vol = np.where(agg.body > 0, agg.body, 0).astype(np.int32)
    vol[later] = 3
    vol[cut.mask] = 4
    vol[voids] = 5
    rgb = {1: PASSIVE_RGB, 2: CONTRACTILE_RGB, 3: LATER_RGB, 4: CUT_RGB, 5: VOID_RGB}
    sect_view = cut_views_of(cut.axis)[1]
    fig, axes = plt.subplots(1, 2, figsize=CUT_PICTURE_IN)
    for ax, view in zip(axes, ("top", sect_view)):
        look, sg, a0, a1, title, xl, yl = _VIEW_AXES[view]
        if view == "top":
            near = _nearest(vol, look, sg)
            shown = agg.mask.any(axis=look), agg.design.any(axis=look)
        else:   # section through the cut's centre, perpendicular to the line of sight
            k = int(np.clip(np.floor(cut.centroid_um[look] / cell + agg.centre[look]), 0, vol.shape[look] - 1))
            near = np.take(vol, k, axis=look)
            shown = np.take(agg.mask, k, axis=look), np.take(agg.design, k, axis=look)
            title = f"section at {'xyz'[look]} = {(k + 0.5 - agg.centre[look]) * cell:+.0f} µm, {title}"
        img = np.ones(near.shape + (3,))
        for code, col in rgb.items():
            img[near == code] = matplotlib.colors.to_rgb(col)
        c0, c1 = agg.centre[a0], agg.centre[a1]
        ext = (-c0 * cell, (img.shape[0] - c0) * cell, -c1 * cell, (img.shape[1] - c1) * cell)
        ax.imshow(img.transpose(1, 0, 2), origin="lower", extent=ext, interpolation="nearest")
        _outline(ax, shown[0], ext, cell, color="#777777", lw=0.6, ls=":")
        _outline(ax, shown[1], ext, cell, color="#111111", lw=0.8)
        if view == "top":
            xs = ext[0] - cell / 2 + cell * np.arange(img.shape[0] + 2)
            ys = ext[2] - cell / 2 + cell * np.arange(img.shape[1] + 2)
            ax.contourf(xs, ys, np.pad(cut.mask.any(axis=look), 1).T.astype(float), levels=[0.5, 1.5],
                        colors="none", hatches=["////"])
            _outline(ax, cut.mask.any(axis=look), ext, cell, color="#b35f00", lw=1.1)
        if cut.plane_um is not None and cut.axis in (a0, a1):
            if cut.axis == a0:
                ax.axvline(cut.plane_um, color="#b35f00", lw=1.0, ls="--")
            else:
                ax.axhline(cut.plane_um, color="#b35f00", lw=1.0, ls="--")
        ax.plot([0], [0], marker="+", color="#000000", ms=8, mew=1.2)
        if view == "top":
            r = 0.72 * ext[1]
            ax.annotate("", xy=(r, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "lw": 1.1, "color": "#000000"})
            ax.text(r, 0, " +x", fontsize=7.5, ha="left", va="center", fontweight="bold")
            if lm is not None and lm.cardiac_centroid_um is not None:
                ax.plot([lm.cardiac_centroid_um[0]], [lm.cardiac_centroid_um[1]], marker="o", mfc="none",
                        mec="#7a0000", ms=6, mew=1.0)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=8)
        ax.set_xlabel(xl, fontsize=7.5, labelpad=1)
        ax.set_ylabel(yl, fontsize=7.5, labelpad=1)
        ax.tick_params(labelsize=7, length=2)
    void = cut.stage == "enclosed"
    fig.suptitle(f"cut {cut.number}: enclosed void, left in place" if void
                 else f"cut {cut.number}: {cut.stage} from {cut.approach}", fontsize=9, y=0.99)
    handles = [] if void else [Patch(color=CUT_RGB, label=f"removed by cut {cut.number}")]
    handles += [Patch(color=LATER_RGB, label="removed later"), Patch(color=PASSIVE_RGB, label="kept: epidermis"),
                Patch(color=CONTRACTILE_RGB, label="kept: cardiac")]
    if voids.any():
        handles.append(Patch(color=VOID_RGB, label="enclosed void (stays)"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False, fontsize=7,
               bbox_to_anchor=(0.5, -0.04), handlelength=1.2, columnspacing=0.8)
    fig.tight_layout(pad=0.3, rect=(0, 0.06, 1, 0.95))
    fig.savefig(path, **_SAVE)
    plt.close(fig)
    return Path(path)
