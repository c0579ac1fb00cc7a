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
from pipeline.protocol.shaping import ShapingPlan, silhouette  # noqa: E402

PASSIVE_RGB = "#22c3b5"      # cyan/green epidermis
CONTRACTILE_RGB = "#e0312b"  # red cardiac tissue
EMPTY_RGB = "#ffffff"
AGGREGATE_RGB = "#d9d9d9"
TISSUE_CMAP = ListedColormap([EMPTY_RGB, PASSIVE_RGB, CONTRACTILE_RGB])
CUT_COLOURS = ["#f4a261", "#8ecae6", "#ffd166", "#b5838d", "#90be6d", "#cdb4db", "#f28482",
               "#84a59d", "#bde0fe", "#e9c46a"]
_SAVE = {"dpi": 150, "metadata": {"Software": None}, "bbox_inches": "tight", "pad_inches": 0.05}
plt.rcParams.update({"font.size": 8, "font.family": "DejaVu Sans", "svg.hashsalt": "xenoloop"})


def render_design(body: np.ndarray, path: Path, um_per_voxel: float | None = None,
                  elev: float = 28, azim: float = -58) -> Path:
    """3-D voxel pictures of the design in build orientation (z up = dorsal):
    left opaque, right with the passive tissue translucent so that cardiac
    tissue inside the body shows."""
    b = np.asarray(body)
    fig = plt.figure(figsize=(7.2, 3.4))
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
        unit = "voxels" if um_per_voxel is None else f"voxels ({um_per_voxel:.1f} µm each)"
        ax.set_xlabel(f"x [{unit}]", labelpad=-4, fontsize=7)
        ax.set_ylabel("y", labelpad=-4, fontsize=7)
        ax.set_zlabel("z (dorsal ↑)", labelpad=-6, fontsize=7)
        ax.tick_params(pad=-2, labelsize=6)
        ax.set_title(title, fontsize=8)
    fig.legend(handles=[Patch(color=PASSIVE_RGB, label="passive (epidermis)"),
                        Patch(color=CONTRACTILE_RGB, label="contractile (cardiac)")],
               loc="upper center", bbox_to_anchor=(0.5, 0.02), ncol=2, frameon=False)
    fig.savefig(path, **_SAVE)
    plt.close(fig)
    return Path(path)


def band_maps(bands: Sequence[Band], um_per_voxel: float, path: Path,
              labels: Sequence[str], ncols: int = 4) -> Path:
    """Top-view maps (seen from dorsal; x right, y up) of bands or slices."""
    n = len(bands)
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(1.75 * ncols, 1.95 * nrows), squeeze=False)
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
        ax.set_title(labels[i], fontsize=6.5)
        ax.tick_params(labelsize=5, length=2)
        ax.set_xlabel("x [µm]", fontsize=5.5, labelpad=1)
        ax.set_ylabel("y [µm]", fontsize=5.5, labelpad=1)
    fig.tight_layout(pad=0.4)
    fig.savefig(path, **_SAVE)
    plt.close(fig)
    return Path(path)


def silhouettes(plan: ShapingPlan, path: Path) -> Path:
    """Top, front and side silhouettes of the aggregate with the design and
    numbered cut regions (thesis Fig. S6 D)."""
    titles = {"top": ("top (from dorsal)", "x [µm]", "y [µm]"),
              "front": ("front (from -y)", "x [µm]", "z [µm]"),
              "side": ("side (from +x)", "y [µm]", "z [µm]")}
    axes_of = {"top": (0, 1), "front": (0, 2), "side": (1, 2)}
    agg = plan.aggregate
    cell = agg.cell_um
    fig, axes = plt.subplots(1, 3, figsize=(7.4, 2.9))
    for ax, view in zip(axes, ("top", "front", "side")):
        s = silhouette(plan, view)
        a0, a1 = axes_of[view]
        img = np.ones(s["aggregate"].shape + (3,))
        img[s["aggregate"]] = matplotlib.colors.to_rgb(AGGREGATE_RGB)
        for c in plan.cuts:
            sel = (s["cut"] == c.number) & (s["design"] == 0)
            img[sel] = matplotlib.colors.to_rgb(CUT_COLOURS[(c.number - 1) % len(CUT_COLOURS)])
        img[s["design"] == PASSIVE] = matplotlib.colors.to_rgb(PASSIVE_RGB)
        img[s["design"] == CONTRACTILE] = matplotlib.colors.to_rgb(CONTRACTILE_RGB)
        lo0, lo1 = -agg.offset[a0] * cell, -agg.offset[a1] * cell
        ext = (lo0, lo0 + img.shape[0] * cell, lo1, lo1 + img.shape[1] * cell)
        ax.imshow(img.transpose(1, 0, 2), origin="lower", extent=ext, interpolation="nearest")
        outline = np.pad(s["design"] > 0, 1).T.astype(float)   # padded: contour needs >= 2x2
        ax.contour(ext[0] - cell / 2 + cell * np.arange(img.shape[0] + 2),
                   ext[2] - cell / 2 + cell * np.arange(img.shape[1] + 2),
                   outline, levels=[0.5], colors="#222222", linewidths=0.6)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        for c in plan.cuts[:20]:
            sel = (s["cut"] == c.number) & (s["design"] == 0)
            if sel.sum() == 0:
                continue
            ij = np.argwhere(sel).mean(0)
            ax.text(lo0 + (ij[0] + 0.5) * cell, lo1 + (ij[1] + 0.5) * cell, str(c.number),
                    ha="center", va="center", fontsize=7, fontweight="bold", color="#111111")
        t, xl, yl = titles[view]
        ax.set_title(t, fontsize=8)
        ax.set_xlabel(xl, fontsize=7)
        ax.set_ylabel(yl, fontsize=7)
        ax.tick_params(labelsize=6)
    fig.tight_layout(pad=0.5)
    fig.savefig(path, **_SAVE)
    plt.close(fig)
    return Path(path)
