"""Pictures of the filters: the score distributions of the robustness filter
(Fig. 7.2I style: the most robust design in red, the others in grey) and the
Fig. S4 selection table (rank, run, failed conditionals, selected), as PNG
and Markdown. All files are written atomically."""

from __future__ import annotations

import math
import os
from typing import Sequence

import numpy as np

from pipeline.io import atomic_path, write_text_atomic

CONDITIONALS = {
    "B1": ("Contiguous tissue regions?",
           "each tissue type is one region; the dorsal- and ventral-most layers each hold one "
           "tissue type under some axis-aligned rotation (the build method stacks layers, Fig. S6)"),
    "B2": ("Stable geometry?",
           "no gap or concavity narrower than the smallest stable width (100 um, Fig. S7), "
           "no enclosed cavity"),
    "B3": ("Mostly passive tissue?",
           "more than 50 % passive tissue, for energy efficiency and room for payloads"),
}


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: str | os.PathLike) -> None:
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=120, metadata={"Software": None})


def plot_robustness(items: Sequence[tuple], path: str | os.PathLike, *, sigma: float,
                    copies: int, seconds: float, task: str = "locomotion") -> None:
    """Box plot of each design's noisy scores in rank order (S7.1); the
    noise-free score is a black cross, the top-ranked design is red.

    ``items``: (design, RobustnessScore) pairs already in rank order;
    ``task``: whose score they are (the y axis says which).

    Parameters
    ----------
    items : sequence of (Design, RobustnessScore)
        In rank order.
    path : str or os.PathLike
        The PNG to write.
    sigma : float
        Phase noise s.d. (rad), for the title.
    copies : int
        Noisy copies per design, for the title.
    seconds : float
        Evaluation time (s), for the title.
    task : str
        The generator's goal whose score the copies got (the y axis label).
    """
    from pipeline.tasks.scores import SCORE_LABEL

    from pipeline.filters.inputs import design_run

    plt = _mpl()
    n = len(items)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.32 * n + 2.0), 4.2))
    if n == 0:
        ax.text(0.5, 0.5, "no design could be scored", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_axis_off()
    else:
        data = [np.asarray(sc.scores) * 100.0 for _, sc in items]  # cm read better than m
        bp = ax.boxplot(data, positions=np.arange(1, n + 1), widths=0.6, patch_artist=True,
                        showfliers=False, medianprops={"color": "black"})
        for i, box in enumerate(bp["boxes"]):
            box.set_facecolor("#d62728" if i == 0 else "#bbbbbb")
            box.set_alpha(0.8)
        rng = np.random.default_rng(0)  # fixed jitter: same picture every run
        for i, vals in enumerate(data):
            ax.scatter(i + 1 + rng.uniform(-0.18, 0.18, len(vals)), vals, s=6,
                       color="#7f0000" if i == 0 else "#555555", zorder=3, linewidths=0)
        ax.scatter(np.arange(1, n + 1), [sc.noise_free * 100.0 for _, sc in items], marker="x",
                   color="black", s=30, zorder=4, label="noise-free")
        labels = []
        for d, sc in items:
            run = design_run(d)
            labels.append(f"{sc.rank}\nrun {run}" if run else f"{sc.rank}\n{d.id}")
        ax.set_xticks(np.arange(1, n + 1))
        ax.set_xticklabels(labels, fontsize=7 if n <= 30 else 5, rotation=0 if n <= 15 else 90)
        ax.set_xlim(0.3, n + 0.7)
        ax.set_xlabel("robustness rank")
        what = SCORE_LABEL.get(task, f"{task} score")
        ax.set_ylabel(f"{what} in {seconds:g} s (cm)" if task == "locomotion" else f"{task}: {what} in {seconds:g} s (cm)")
        ax.legend(loc="upper right", fontsize=8, frameon=False)
        ax.grid(axis="y", alpha=0.3)
    ax.set_title(f"Robustness filter (S7.1)\n{copies} noisy copies per design, phase noise "
                 f"\u03c3 = {sigma / math.pi:.2f}\u03c0 rad; ranked by median", fontsize=9)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def _selected_text(r: dict) -> str:
    return {"yes": "yes", "fallback": "fallback"}.get(r.get("selected"), "")


def _failed_text(row: dict) -> str:
    if row.get("error"):
        return "error"
    failed = row.get("failed", "")
    return failed if failed else "None"


def fig_s4_markdown(rows: Sequence[dict], title: str = "Build filter (Fig. S4)") -> str:
    """Markdown version of the Fig. S4 table (with the reasons).

    Parameters
    ----------
    rows : sequence of dict
        ``build_filter.csv`` rows in robustness order.
    title : str

    Returns
    -------
    str
        The Markdown page.
    """
    lines = [f"# {title}", "",
             "Designs in robustness order (S7.1), each judged by the three conditionals of the "
             "build filter (S7.2). The first design that fails none is selected for build.", "",
             "| Rank | Run | Design | Failed conditional | Selected | Build up | Reason |",
             "|---:|---:|---|---|:---:|:---:|---|"]
    if not any(r.get("selected") == "yes" for r in rows):
        lines[2] += " **No design passes B1-B3: none selected.**"
        fb = [r.get("id", "") for r in rows if r.get("selected") == "fallback"]
        if fb:
            lines[2] += (f" Passed on anyway (`fallback: top`): {', '.join(fb)}; its protocol is "
                         "stamped \"not buildable\".")
    for r in rows:
        reason = (r.get("reason") or "").replace("|", "\\|")
        lines.append(f"| {r.get('rank', '')} | {r.get('run', '')} | {r.get('id', '')} | "
                     f"{_failed_text(r)} | {_selected_text(r)} | "
                     f"{r.get('build_up', '')} | {reason} |")
    lines += ["", "Conditionals:", ""]
    for k, (q, text) in CONDITIONALS.items():
        lines.append(f"- **{k}. {q}** {text}.")
    lines.append("")
    return "\n".join(lines)


def render_fig_s4(rows: Sequence[dict], png_path: str | os.PathLike | None,
                  md_path: str | os.PathLike | None, title: str = "Build filter (Fig. S4)") -> None:
    """The Fig. S4 table: rank, run, failed conditional(s), selected.

    Parameters
    ----------
    rows : sequence of dict
        ``build_filter.csv`` rows in robustness order.
    png_path : str or os.PathLike or None
        The figure to write; None writes none.
    md_path : str or os.PathLike or None
        The Markdown table to write (:func:`fig_s4_markdown`); None writes none.
    title : str
    """
    if md_path is not None:
        write_text_atomic(md_path, fig_s4_markdown(rows, title))
    if png_path is None:
        return
    plt = _mpl()
    n = max(1, len(rows))
    row_h, top, bottom = 0.28, 0.55, 0.9  # inches: table row, title band, legend band
    fig_h = top + row_h * (n + 1) + bottom
    fig = plt.figure(figsize=(8.0, fig_h))
    ax = fig.add_axes([0.03, bottom / fig_h, 0.94, row_h * (n + 1) / fig_h])
    ax.set_axis_off()
    cells = [[str(r.get("rank", "")), str(r.get("run", "")), str(r.get("id", ""))[:28],
              _failed_text(r), {"yes": "select for build", "fallback": "fallback (stamped)"}.get(
                  r.get("selected"), "")]
             for r in rows] or [["", "", "(no designs)", "", ""]]
    table = ax.table(cellText=cells, colLabels=["Rank", "Run", "Design", "Failed conditional", ""],
                     bbox=[0, 0, 1, 1], cellLoc="center", colWidths=[0.1, 0.1, 0.34, 0.24, 0.22])
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    for (i, j), cell in table.get_celld().items():
        cell.set_edgecolor("#999999")
        if i == 0:
            cell.set_facecolor("#e8e8e8")
            cell.set_text_props(weight="bold")
        elif rows and i - 1 < len(rows):
            r = rows[i - 1]
            if r.get("selected") == "yes":
                cell.set_facecolor("#c7e9c0")
            elif r.get("selected") == "fallback":
                cell.set_facecolor("#fee8c8")
            elif r.get("error"):
                cell.set_facecolor("#fde0dd")
    fig.text(0.5, 1 - 0.5 * top / fig_h, title, ha="center", va="center", fontsize=11, weight="bold")
    if not any(r.get("selected") == "yes" for r in rows):
        fig.text(0.97, 1 - 0.85 * top / fig_h, "no design passes B1-B3: none selected", ha="right",
                 va="center", fontsize=7.5, color="#a50f15")
    legend = "\n".join(f"{k}. {q} {text}." for k, (q, text) in CONDITIONALS.items())
    fig.text(0.04, (bottom - 0.12) / fig_h, legend, ha="left", va="top", fontsize=6.5, wrap=True)
    _save(fig, png_path)
    plt.close(fig)
