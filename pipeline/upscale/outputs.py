"""One design's upscaling folder (thesis S4.1, S11, Fig. S18): the
upscaled designs, the resolution table (the S18 table) and figure, and the
summary. The file layout is the ``xenoloop upscale`` command's
(``stages/upscale.py``)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Sequence

from pipeline.design import load_design
from pipeline.io import write_csv_atomic, write_json_atomic, write_text_atomic
from pipeline.sim import load_environment
from pipeline.upscale import DEFAULT_DAMPING, ResolutionRow, compare_resolutions, surface_voxels, upscale
from pipeline.upscale.figure import render_fig_s18

log = logging.getLogger("xenoloop.upscale")
#: the columns of resolution.csv, in order
COLUMNS = list(ResolutionRow.__dataclass_fields__)


def upscale_to_folder(src: Path, out: Path, factors: Sequence[int], env_name: str, seconds: float | None,
                      settle: float | None, damping: str = DEFAULT_DAMPING,
                      simulate: bool = True) -> list[ResolutionRow]:
    """One design on K-times finer lattices (thesis S11, Fig. S18), written to
    ``out``: ``{id}-x{K}.design.json`` per K, and unless ``simulate`` is
    False ``resolution.csv`` / ``resolution.md``; always ``fig_s18.png`` and
    ``summary.json``. Returns the resolution rows (empty without
    simulation)."""
    d = load_design(src)
    env = load_environment(env_name)
    out.mkdir(parents=True, exist_ok=True)
    if not simulate:
        designs = [upscale(d, k, voxel_size=env.voxel_size) for k in sorted({1, *factors})]
        rows = []
    else:
        designs, rows = compare_resolutions(d, env, factors, seconds, settle, damping=damping)
    paths = []
    for u in designs:
        k = int(u.extra.get("upscale", 1))
        paths.append(u.save(out / f"{d.id}-x{k}.design.json"))
        log.info("%s x%d: %s, %d voxels (%d surface) -> %s", d.id, k, "x".join(map(str, u.shape)),
                 u.n_voxels, surface_voxels(u.body), paths[-1])
    if rows:
        dicts = [r.to_dict() for r in rows]
        write_csv_atomic(out / "resolution.csv", COLUMNS, dicts)
        write_text_atomic(out / "resolution.md", resolution_markdown(rows))
        for r in rows:
            log.info("x%d: displacement %.4f m (%.2f body lengths), heading %.1f deg (%+.1f), contact %.3f, "
                     "%.3f ms/step", r.factor, r.displacement_m, r.displacement_body_lengths, r.direction_deg,
                     r.direction_change_deg, r.contact_fraction, r.ms_per_step)
    render_fig_s18(out / "fig_s18.png", designs, rows)
    write_json_atomic(out / "summary.json", {
        "design": str(src), "id": d.id, "environment": env.name, "voxel_size": env.voxel_size,
        "damping": damping,
        "seconds": seconds if seconds is not None else env.eval_time,
        "settle": settle if settle is not None else env.settle_time,
        "designs": [str(p) for p in paths], "rows": [r.to_dict() for r in rows]}, indent=1)
    return rows


def resolution_markdown(rows: list[ResolutionRow]) -> str:
    """resolution.md: the S18 table, one row per K."""
    head = ("| K | lattice | voxels | surface | dt (s) | zeta_global | steps | displacement (m) | body lengths "
            "| heading (deg) | heading change | contact fraction | ms / step | voxel-steps / s |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r.factor} | {r.lattice} | {r.n_voxels} | {r.n_surface} | {r.dt_s:.3g} | {r.zeta_global:.3g} | {r.steps} "
        f"| {r.displacement_m:.4f} | {r.displacement_body_lengths:.3f} | {r.direction_deg:.1f} "
        f"| {r.direction_change_deg:+.1f} | {r.contact_fraction:.3f} | {r.ms_per_step:.3f} "
        f"| {r.voxel_steps_per_s:.3g} |\n" for r in rows)
