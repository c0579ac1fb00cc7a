"""Fig. 7.4-style picture: silico trajectories (pink) against vivo tracks
(blue), upright (C) and inverted (F), all starting at the origin, in um, in
the design frame."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def plot_transfer(path, silico_up: Sequence[np.ndarray], silico_down: Sequence[np.ndarray],
                  vivo_up: Sequence[np.ndarray], vivo_down: Sequence[np.ndarray], title: str = "") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pipeline.io import atomic_path

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.4), dpi=100)
    allxy = [np.asarray(a).reshape(-1, 2) for a in (*silico_up, *silico_down, *vivo_up, *vivo_down)]
    lim = max([float(np.abs(a).max()) for a in allxy if a.size] + [1.0]) * 1.1
    for ax, sil, viv, name in ((axes[0], silico_up, vivo_up, "upright"),
                               (axes[1], silico_down, vivo_down, "inverted")):
        for k, xy in enumerate(sil):
            xy = np.asarray(xy).reshape(-1, 2)
            ax.plot(xy[:, 0], xy[:, 1], color="#e377c2", lw=0.8, alpha=0.7,
                    label=f"in silico ({len(sil)})" if k == 0 else None)
        for k, xy in enumerate(viv):
            xy = np.asarray(xy).reshape(-1, 2)
            ax.plot(xy[:, 0], xy[:, 1], color="#1f77b4", lw=1.0, alpha=0.8,
                    label=f"in vivo ({len(viv)})" if k == 0 else None)
        ax.plot([0], [0], "k+", ms=8)
        ax.set_xlim(-lim, lim), ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xlabel("x (um, design frame)"), ax.set_ylabel("y (um)")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
        if sil or viv:
            ax.legend(fontsize=8, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    plt.close(fig)
