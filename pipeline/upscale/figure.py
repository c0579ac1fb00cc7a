"""Fig. S18 (thesis S11): the same design drawn at every resolution at the
same physical scale, its behaviour at each in the titles."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE, Design
from pipeline.io import atomic_path
from pipeline.upscale import ResolutionRow


def shaded(body: np.ndarray, elevation: float = 30.0, azimuth: float = -60.0, size: int = 320,
           px_per_coarse_voxel: float = 22.0, factor: int = 1) -> np.ndarray:
    """An RGB picture of the body at a fixed physical scale: passive
    cyan/green, contractile red, faces shaded by orientation."""
    from matplotlib.colors import to_rgb

    from pipeline.imaging.render import render
    from pipeline.protocol.figures import CONTRACTILE_RGB, PASSIVE_RGB

    r = render(body, elevation, azimuth, size=(size, size), fit="scale", px_per_voxel=px_per_coarse_voxel / factor)
    img = np.ones((size, size, 3))
    light = np.array([0.85, 0.7, 0.95, 0.75, 1.0, 0.55])   # +x -x +y -y +z -z
    for tissue, colour in ((PASSIVE, PASSIVE_RGB), (CONTRACTILE, CONTRACTILE_RGB)):
        m = r.labels == tissue
        img[m] = np.array(to_rgb(colour))[None, :] * light[r.normal[m]][:, None]
    return img


def render_fig_s18(path: Path, designs: list[Design], rows: list[ResolutionRow]) -> None:
    """Fig. S18 style: the same design at every resolution, same scale."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_k = {r.factor: r for r in rows}
    fig, axes = plt.subplots(1, len(designs), figsize=(3.2 * len(designs), 3.6), dpi=100, squeeze=False)
    for ax, d in zip(axes[0], designs):
        k = int(d.extra.get("upscale", 1))
        ax.imshow(shaded(d.body, factor=k), interpolation="nearest")
        ax.set_axis_off()
        title = f"K = {k}: {'x'.join(map(str, d.shape))}, {d.n_voxels} voxels"
        if k in by_k:
            r = by_k[k]
            title += (f"\n{r.displacement_m:.3f} m ({r.displacement_body_lengths:.2f} BL), "
                      f"heading {r.direction_deg:.0f} deg\ncontact {r.contact_fraction:.2f}, "
                      f"{r.ms_per_step:.2f} ms/step")
        ax.set_title(title, fontsize=8)
    how = "genome re-expressed" if "genome" in designs[0].extra else "voxels subdivided"
    fig.suptitle(f"{designs[0].id}: finer lattices of the same physical size, {how} (S11, Fig. S18)", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
