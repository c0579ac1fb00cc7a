"""``xenoloop view``: look at a cycle's candidate designs in the browser
(docs/architecture.md "Look and feel"; thesis Fig. 7.1-7.2, S7.1-S7.2, S9).

    xenoloop view results/                       # every cycle under results/
    xenoloop view results/cycle1 --port 8090
    xenoloop view examples/designs/*.design.json

Starts a viser web server (bound to 127.0.0.1 unless --host says otherwise),
prints its URL and serves until Ctrl-C. The page lists the candidates with
their cycle, run, robustness rank and build-filter verdicts B1-B3 (with
reasons), shows the chosen design as a coloured surface mesh (passive cyan,
contractile red), replays its simulated trajectories (``*.trajectory.npz``
beside the design or in results/cycle{N}/viewer/trajectories/, or simulated on
demand), and exports GLB/STL. A design file that cannot be read is listed
with its error; the others are still shown.

On a remote machine (cluster head node), keep the default host and tunnel:
``ssh -L 8080:127.0.0.1:8080 HOST``, then open http://127.0.0.1:8080/ here.
Precompute replays with ``--prepare DIR`` (what the ``viewer_trajectories``
Snakemake rule runs) or press "Simulate" in the page.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path



def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="browse candidate designs in a viser web viewer",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("inputs", nargs="+", type=Path, metavar="RESULTS_DIR_OR_DESIGN_FILE",
                   help="results directory (with cycle*/...), a directory of *.design.json, or design files")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080,
                   help="port (default 8080; 0 = any free port; a busy port moves to the next free one)")
    p.add_argument("--export-dir", type=Path, default=Path("viewer_exports"),
                   help="where the Export GLB/STL buttons write (default ./viewer_exports)")
    p.add_argument("--env", default=None, help="environment for on-demand simulation (default: the settings', "
                                              "else water)")
    p.add_argument("--sim-seconds", type=float, default=None,
                   help="evaluation time of on-demand simulation (default: the environment's)")
    p.add_argument("--lab-data", type=Path, default=None,
                   help="lab-data root with cycle{N}/{organism}/ (default: lab_data beside the results dir)")
    p.add_argument("--body-length-um", type=float, default=None,
                   help="in-vivo body length used to scale lab tracks to voxels (default: the settings' "
                        "build_filter.body_length_um, S7.2: 850 um)")
    p.add_argument("--check", action="store_true",
                   help="build the catalogue, print it and exit without serving")
    g = p.add_argument_group("precompute replays instead of serving (the Snakemake rule uses this)")
    g.add_argument("--prepare", type=Path, default=None, metavar="OUT_DIR",
                   help="simulate the chosen candidates upright + inverted and write "
                        "OUT_DIR/{id}[.inverted|.noisyNN].trajectory.npz, then exit")
    g.add_argument("--which", default=None, choices=["champions", "selected", "passing"],
                   help="whose replays: champions (all, default), selected, passing")
    g.add_argument("--rate", type=float, default=None, help="trajectory sample rate in Hz (default 30)")
    g.add_argument("--noisy", type=int, default=None,
                   help="also N noisy runs per orientation (S9.1 phase noise; default 0)")
    g.add_argument("--sigma", type=float, default=None,
                   help="phase noise s.d. (rad) for --noisy (default 0.4 pi)")
    g.add_argument("--seed", type=int, default=None, help="noise seed for --noisy (default 1)")
    from pipeline.settings import add_arguments
    add_arguments(p, "viewer: section and environment")
    p.set_defaults(func=main)


def resolve_settings(args: argparse.Namespace) -> None:
    """defaults < --config < --settings < flags (pipeline/settings.py), the
    resolved values written back onto ``args``."""
    from pipeline.filters.settings import SHARED as BUILD_FILTER
    from pipeline.settings import ENVIRONMENT, Settings
    from pipeline.viewer.prepare import OPTIONS

    body = "build_filter.body_length_um"
    flags = {"which": args.which, "rate_hz": args.rate, "seconds": args.sim_seconds, "noisy": args.noisy,
             "sigma": args.sigma, "seed": args.seed, "environment": args.env, body: args.body_length_um}
    v = Settings.layered("viewer", OPTIONS, shared={**ENVIRONMENT, body: BUILD_FILTER[body]},
                         ignore=set(BUILD_FILTER) - {body}, config=args.config, settings=args.settings,
                         flags=flags).values
    args.body_length_um = v[body]
    args.which, args.rate, args.sim_seconds = v["which"], v["rate_hz"], v["seconds"]
    args.noisy, args.sigma, args.seed, args.env = v["noisy"], v["sigma"], v["seed"], v["environment"]


def main(args: argparse.Namespace) -> int:
    from pipeline.viewer.catalog import CatalogError, build_catalog

    resolve_settings(args)

    try:
        catalog = build_catalog(args.inputs, lab_data=args.lab_data)
    except CatalogError as exc:
        print(f"xenoloop view: error: {exc}", file=sys.stderr)
        return 2
    n_bad = sum(1 for c in catalog.candidates if c.error)
    print(f"xenoloop view: {len(catalog.candidates)} candidate(s), {n_bad} unreadable", flush=True)
    for c in catalog.candidates:
        if c.error:
            print(f"  unreadable: {c.error}", file=sys.stderr)
    for p in catalog.problems:
        print(f"  warning: {p}", file=sys.stderr)
    if args.prepare is not None:
        from pipeline.viewer.prepare import choose, prepare_trajectories

        cands = choose(catalog, args.which)
        written = prepare_trajectories(cands, args.prepare, env=args.env, seconds=args.sim_seconds,
                                       record_hz=args.rate, noisy=args.noisy, sigma=args.sigma,
                                       seed=args.seed)
        print(f"xenoloop view: wrote {len(written)} trajectories for {len(cands)} design(s) to {args.prepare}")
        return 0
    if args.check:
        for c in catalog.candidates:
            print(f"  {c.label()}  [{c.verdict_text()}]  trajectories: {','.join(c.trajectories) or '-'}")
        return 0
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(f"xenoloop view: warning: binding {args.host}: the viewer is reachable from other machines",
              file=sys.stderr)
    from pipeline.viewer.app import ViewerApp

    app = ViewerApp(catalog, host=args.host, port=args.port, export_dir=args.export_dir, env=args.env,
                    sim_seconds=args.sim_seconds, body_length_um=args.body_length_um)
    url = app.start()
    app.serve_forever(ready=lambda: print(f"xenoloop view: open {url} in a browser (Ctrl-C to stop)",
                                          flush=True))
    print("xenoloop view: stopped", flush=True)
    return 0
