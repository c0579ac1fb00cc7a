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

The work is done by :mod:`pipeline.upscale`; this module reads the options
and calls it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline import settings as _settings
from pipeline.upscale import OPTIONS as UPSCALE_OPTIONS
from pipeline.upscale import DAMPING_MODES, DEFAULT_DAMPING, ResolutionRow
from pipeline.upscale.filter import passing_in_rank_order, write_ranks
from pipeline.upscale.outputs import upscale_to_folder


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
        files = passing_in_rank_order(files, args.build_filter, args.top)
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


def _one(src: Path, out: Path, args: argparse.Namespace) -> tuple[int, list[ResolutionRow]]:
    return 0, upscale_to_folder(src, out, args.factor, args.env, args.seconds, args.settle, damping=args.damping,
                                simulate=not args.no_simulate)
