"""``xenoloop transfer``: the transferability filter (thesis 7.4, S9,
Fig. 7.4, Fig. S8) and the constraints it feeds back (Fig. 7.1, S6).

Reads a lab cycle folder (``lab_data/cycle{N}``, layout in
``lab_data/README.md``) and the designs the organisms embody, and writes
into ``--out``:

``structure.csv``      per picture: structural error (um, fraction of the
                       diameter), best pose, per-tissue Hausdorff and IoU,
                       the best-matching candidate design
``behaviour.csv``      per lab track: smoothed net displacement, heading
                       (design frame), direction (forward/left/backward/right)
``silico.csv``         per noisy simulation: displacement, heading, contact
``stats.json``         the three S9.1 tests with the test named, BH-adjusted
``plots/fig74_{design}.png``  silico vs vivo trajectories (Fig. 7.4 C, F)
``overlays/{organism}/{picture}.png``  Hausdorff worst points (Fig. S8)
``constraints.yaml``   constraints for the next cycle with their evidence
``next_cycle.yaml``    the environment/generator/build_filter/protocol settings
                       with the enabled constraints applied (a preview; the
                       next cycle's generator, build filter and protocol
                       stage read constraints.yaml themselves)
``report.md``, ``errors.json``  what was read, what could not be and why

Steps (Snakemake runs them as separate jobs so new pictures rescore only
their organism): ``--step structure --organism NAME`` writes
``organisms/NAME/structure.json``; ``--step silico --design-id ID`` writes
``silico/ID.json``; ``--step gather`` builds everything else from those
(computing any that are missing). ``--step all`` (default) does all of it.

The work is done by :mod:`pipeline.transfer`; this module reads the options
and the config and calls it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pipeline.io import load_mapping
from pipeline.labdata.loader import LabFileError, organism_folders
from pipeline.settings import Settings
from pipeline.transfer import TransferConfig, find_designs, gather, score_organism, silico_for
from pipeline.transfer.config import transfer_settings


# -- command -----------------------------------------------------------------
def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("transfer", help="transferability filter: score lab data, write constraints (S9)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("lab_dir", type=Path, help="lab cycle folder, e.g. lab_data/cycle1")
    p.add_argument("--designs", nargs="+", type=Path, required=True,
                   help="design files and/or folders searched for *.design.json (e.g. results/cycle1)")
    p.add_argument("--out", type=Path, required=True, help="output folder, e.g. results/cycle1/transfer")
    p.add_argument("--config", type=Path, default=None,
                   help="workflow config YAML (its transfer: section, environment, generator:, build_filter:, "
                        "protocol:)")
    p.add_argument("--settings", "--config-json", dest="settings", default=None, metavar="JSON",
                   help="settings document as JSON (the workflow passes one): transfer, environment, "
                        "generator, build_filter, protocol; above --config (docs/settings.md)")
    p.add_argument("--step", choices=("all", "structure", "silico", "gather"), default="all")
    p.add_argument("--organism", default=None, help="with --step structure: the organism folder name")
    p.add_argument("--design-id", default=None, help="with --step silico: the design id")
    p.add_argument("--cycle", type=int, default=None, help="cycle number (default: from LAB_DIR name)")
    p.add_argument("--review", type=Path, default=None,
                   help="a person's decisions on constraints (default LAB_DIR/constraints.review.yaml)")
    p.add_argument("--build-filter", type=Path, default=None,
                   help="the cycle's build_filter.csv: its B1-B3 verdicts are evidence for the next cycle's "
                        "generator constraints (rule F1)")
    p.set_defaults(func=main)


def _load_cfg(args: argparse.Namespace) -> tuple[dict, Settings]:
    """The config as given (``--config`` file, then the ``--settings``
    document over it, section by section) and its resolved, checked
    settings: defaults < --config < --settings (pipeline/settings.py)."""
    cfg: dict = {}
    s = transfer_settings()
    if args.config is not None:
        cfg = load_mapping(args.config)   # missing or malformed: an error naming the file
        s.update(cfg, str(args.config))
    if args.settings:
        try:
            over = json.loads(args.settings)
        except json.JSONDecodeError as exc:
            raise ValueError(f"--settings: invalid JSON: {exc}") from None
        s.update(over, "--settings", layer=2)
        for k, v in over.items():
            if isinstance(v, dict) and isinstance(cfg.get(k), dict):
                cfg[k] = {**cfg[k], **v}
            else:
                cfg[k] = v
    return cfg, s


def main(args: argparse.Namespace) -> int:
    cfg, settings = _load_cfg(args)
    tc = TransferConfig.from_settings(settings)
    designs, derr = find_designs(list(args.designs))
    if args.step != "silico":
        organism_folders(args.lab_dir)   # missing or empty lab folder: error before anything is written
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    cycle = args.cycle
    if cycle is None:
        name = args.lab_dir.name
        cycle = int(name[5:]) if name.startswith("cycle") and name[5:].isdigit() else None
    if args.step == "structure":
        if not args.organism:
            raise ValueError("--step structure needs --organism NAME")
        folder = next((f for f in organism_folders(args.lab_dir) if f.name == args.organism), None)
        if folder is None:
            raise LabFileError(args.lab_dir / args.organism, "folder", "is not an organism folder of "
                                                                       f"{args.lab_dir}")
        score_organism(folder, designs, tc, out)
        return 0
    if args.step == "silico":
        if not args.design_id or args.design_id not in designs:
            raise ValueError(f"--step silico needs --design-id, one of: {', '.join(sorted(designs)) or '(none)'}")
        silico_for(designs[args.design_id], tc, out)
        return 0
    review = args.review or (args.lab_dir / "constraints.review.yaml")
    # step all recomputes everything; earlier per-organism and silico results
    # are replaced file by file (atomically), never deleted up front
    return gather(args.lab_dir, designs, derr, tc, out, cfg, cycle, review, reuse=args.step != "all",
                  build_filter=args.build_filter)
