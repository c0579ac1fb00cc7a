"""``xenoloop upscale``: a design on K-times finer lattices of the same
physical size, simulated at every resolution (thesis S4.1, S11, Fig. S18).

``xenoloop upscale DESIGN_OR_RUN_DIR --factor 2 3 --out DIR [--env water]
[--seconds S] [--settle S] [--no-simulate]`` re-expresses the design's CPPN
genome on each finer lattice (a design without a genome is subdivided, each
voxel into K^3), with voxel edge L/K and every material constant per volume
unchanged (``pipeline.upscale``), and writes to ``DIR``:

* ``{id}-x{K}.design.json`` for every K (K = 1 is the design itself);
* ``resolution.csv`` / ``resolution.md``: per K the lattice, voxels, surface
  voxels, volume, dt, steps, displacement (m and body lengths), heading and
  its change from K = 1, floor-contact fraction, stability and the wall time
  per step (the S18 table); ``--damping`` says how the global damping
  follows the voxel size (``pipeline.upscale``);
* ``fig_s18.png``: the design drawn at every resolution at the same physical
  scale (Fig. S18 style), with its behaviour in the titles;
* ``summary.json``.

A run directory stands for its ``champion.design.json``. ``--k`` is the
former spelling of ``--factor``.

Several designs (S11's upscaling filter, the workflow's ``upscale:``
section): each gets the files above in ``DIR/{id}/``, and ``DIR/ranks.csv``
/ ``ranks.md`` list every design's displacement and rank at every K, with
Spearman's rho between the K = 1 ranks and each finer K (whether the coarse
population ranks designs as the fine one would). ``--build-filter CSV
--top N`` keeps the N best-ranked designs that pass B1-B3 in that build
filter table (robustness order).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE, Design, load_design
from pipeline import settings as _settings
from pipeline.io import atomic_path, write_csv_atomic, write_json_atomic, write_text_atomic
from pipeline.sim import load_environment
from pipeline.upscale import OPTIONS as UPSCALE_OPTIONS
from pipeline.upscale import (DAMPING_MODES, DEFAULT_DAMPING, ResolutionRow, compare_resolutions, surface_voxels,
                              upscale)

log = logging.getLogger("xenoloop.upscale")
COLUMNS = list(ResolutionRow.__dataclass_fields__)


def register(sub: argparse._SubParsersAction) -> None:
    u = sub.add_parser("upscale", help="a design on K-times finer lattices, simulated at each (S11, Fig. S18)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    u.add_argument("design", type=Path, nargs="+",
                   help="design files or run directories (their champion.design.json), or a folder of designs")
    u.add_argument("--factor", "--k", dest="factor", type=int, nargs="+", default=None,
                   help="refinement factors K (default " + " ".join(map(str, UPSCALE_OPTIONS["factors"].default))
                        + "); K = 1 is always included")
    u.add_argument("--out", type=Path, required=True, help="output directory")
    u.add_argument("--env", default=None, help="land | water | ENV.yaml (the K = 1 environment; default: "
                                                "the settings', else water)")
    u.add_argument("--seconds", type=float, default=None, help="evaluation time (s); default the env's")
    u.add_argument("--settle", type=float, default=None, help="settle time (s); default the env's")
    u.add_argument("--damping", choices=DAMPING_MODES, default=DEFAULT_DAMPING,
                   help="global damping per volume (zeta_global / K, default) or the ratio per voxel unchanged")
    u.add_argument("--no-simulate", action="store_true", help="only write the upscaled designs")
    u.add_argument("--build-filter", type=Path, default=None,
                   help="build_filter.csv: keep the designs that pass B1-B3, in its rank order")
    u.add_argument("--top", type=int, default=None, help="with --build-filter: the N best-ranked passing designs")
    _settings.add_arguments(u, "upscale: section and environment")
    u.set_defaults(func=main)


def _design_path(p: Path) -> Path:
    return p / "champion.design.json" if p.is_dir() else p


def _design_files(paths: list[Path]) -> list[Path]:
    files: list[Path] = []
    for p in paths:
        if p.is_dir() and not (p / "champion.design.json").exists():
            files += sorted(p.glob("*.design.json"))
        else:
            files.append(_design_path(p))
    return files


def _passing_in_rank_order(files: list[Path], table: Path, top: int | None) -> list[Path]:
    """The designs that pass B1-B3 in ``table``, best robustness rank first."""
    from pipeline.io import load_csv_rows

    rows = load_csv_rows(table)
    by_id = {f.name[: -len(".design.json")]: f for f in files}
    ranked = []
    for i, r in enumerate(rows):
        for key in ("id", "rank", "B1", "B2", "B3"):
            if key not in r:
                raise ValueError(f"{table}: row {i + 2}: no column '{key}'")
        if all(r[c] == "pass" for c in ("B1", "B2", "B3")) and r["id"] in by_id:
            ranked.append((int(r["rank"]), by_id[r["id"]]))
    chosen = [f for _, f in sorted(ranked, key=lambda t: t[0])]
    return chosen[:top] if top is not None else chosen


def resolve_settings(args: argparse.Namespace) -> None:
    """defaults < --config < --settings < flags (pipeline/settings.py), the
    resolved values written back onto ``args``."""
    s = _settings.Settings.layered(
        "upscale", UPSCALE_OPTIONS, shared=_settings.ENVIRONMENT, config=args.config, settings=args.settings,
        flags={"top": args.top, "factors": args.factor, "seconds": args.seconds, "environment": args.env})
    v = s.values
    args.factor, args.seconds, args.env = list(v["factors"]), v["seconds"], v["environment"]
    args.top = v["top"] or None   # 0: no limit here (in the workflow, 0 keeps the rule off)


def main(args: argparse.Namespace) -> int:
    resolve_settings(args)
    files = _design_files(list(args.design))
    if args.build_filter is not None:
        files = _passing_in_rank_order(files, args.build_filter, args.top)
    elif args.top is not None:
        files = files[: args.top]
    if not files:
        raise ValueError("upscale: no design to upscale" + (f" passes B1-B3 in {args.build_filter}"
                                                           if args.build_filter else ""))
    out = Path(args.out)
    if len(files) == 1 and args.build_filter is None:
        return _one(files[0], out, args)[0]
    displacement: dict[str, dict[int, float]] = {}
    for f in files:
        d_id = f.name[: -len(".design.json")]
        rc, rows = _one(f, out / d_id, args)
        displacement[d_id] = {r.factor: r.displacement_m for r in rows if r.stable}
    write_ranks(out, displacement)
    return 0


def write_ranks(out: Path, displacement: dict[str, dict[int, float]]) -> dict[int, float | None]:
    """ranks.csv / ranks.md: displacement and rank per design and K, and
    Spearman's rho per K against K = 1 (S11)."""
    from pipeline.upscale import rank_preservation

    ks = sorted({k for row in displacement.values() for k in row})
    ranks: dict[int, dict[str, int]] = {}
    for k in ks:
        order = sorted((d for d in displacement if k in displacement[d]), key=lambda d: -displacement[d][k])
        ranks[k] = {d: i + 1 for i, d in enumerate(order)}
    rho = rank_preservation(displacement)
    cols = ["id"] + [f"displacement_x{k}_m" for k in ks] + [f"rank_x{k}" for k in ks]
    rows = [{"id": d, **{f"displacement_x{k}_m": round(displacement[d][k], 6) if k in displacement[d] else ""
                         for k in ks},
             **{f"rank_x{k}": ranks[k].get(d, "") for k in ks}} for d in displacement]
    out.mkdir(parents=True, exist_ok=True)
    write_csv_atomic(out / "ranks.csv", cols, rows)
    lines = ["| design | " + " | ".join(f"K = {k} (m, rank)" for k in ks) + " |",
             "|---|" + "---|" * len(ks)]
    for r in rows:
        lines.append(f"| {r['id']} | " + " | ".join(
            f"{r[f'displacement_x{k}_m']} ({r[f'rank_x{k}']})" if r[f"rank_x{k}"] != "" else "unstable"
            for k in ks) + " |")
    lines.append("")
    for k, v in rho.items():
        lines.append(f"Spearman's rho, K = 1 vs K = {k}: " + (f"{v:+.3f}" if v is not None else
                     "n/a (fewer than three designs, or ties)") + f" over {len(displacement)} designs.")
    write_text_atomic(out / "ranks.md", "\n".join(lines) + "\n")
    write_json_atomic(out / "ranks.json", {"spearman": {str(k): v for k, v in rho.items()},
                                           "designs": displacement}, indent=1)
    for k, v in rho.items():
        log.info("rank preservation K = 1 vs %d: rho = %s over %d designs", k,
                 "n/a" if v is None else f"{v:+.3f}", len(displacement))
    return rho


def _one(src: Path, out: Path, args: argparse.Namespace) -> tuple[int, list[ResolutionRow]]:
    d = load_design(src)
    env = load_environment(args.env)
    out.mkdir(parents=True, exist_ok=True)
    if args.no_simulate:
        designs = [upscale(d, k, voxel_size=env.voxel_size) for k in sorted({1, *args.factor})]
        rows = []
    else:
        designs, rows = compare_resolutions(d, env, args.factor, args.seconds, args.settle, damping=args.damping)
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
        "damping": args.damping,
        "seconds": args.seconds if args.seconds is not None else env.eval_time,
        "settle": args.settle if args.settle is not None else env.settle_time,
        "designs": [str(p) for p in paths], "rows": [r.to_dict() for r in rows]}, indent=1)
    return 0, rows


def resolution_markdown(rows: list[ResolutionRow]) -> str:
    head = ("| K | lattice | voxels | surface | dt (s) | zeta_global | steps | displacement (m) | body lengths "
            "| heading (deg) | heading change | contact fraction | ms / step | voxel-steps / s |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r.factor} | {r.lattice} | {r.n_voxels} | {r.n_surface} | {r.dt_s:.3g} | {r.zeta_global:.3g} | {r.steps} "
        f"| {r.displacement_m:.4f} | {r.displacement_body_lengths:.3f} | {r.direction_deg:.1f} "
        f"| {r.direction_change_deg:+.1f} | {r.contact_fraction:.3f} | {r.ms_per_step:.3f} "
        f"| {r.voxel_steps_per_s:.3g} |\n" for r in rows)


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
