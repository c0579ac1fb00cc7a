# Helpers shared by all rule modules (snakemake-workflow catalog style):
# config validation, the workspace, and the targets of `rule all`.
import sys
from pathlib import Path

from snakemake.utils import validate

validate(config, schema="../schemas/config.schema.yaml")

WS = config.get("workspace", "results")
CYCLES = int(config.get("cycles", 1))

# rule modules in loop order (thesis Fig. 7.1)
STAGE_RULE_FILES = [
    "workflow/rules/simulate.smk",
    "workflow/rules/generator.smk",
    "workflow/rules/filters.smk",
    "workflow/rules/protocol.smk",
    "workflow/rules/transfer.smk",
    "workflow/rules/viewer.smk",
]

EXAMPLE_DESIGNS = sorted(p.name[: -len(".design.json")] for p in Path("examples/designs").glob("*.design.json"))


def _lab_cycle_ready(cycle):
    """Lab data for ``cycle`` is in (at least one organism folder with a
    metadata.yaml under lab_data/cycle{N})."""
    lab = Path(str((config.get("transfer") or {}).get("lab_dir", "lab_data"))) / f"cycle{cycle}"
    return lab.is_dir() and any((p / "metadata.yaml").is_file() for p in lab.iterdir())


def cycle_outputs(cycle):
    """What one design-manufacture cycle produces before the lab (Fig. 7.1):
    champions, the robustness and build filter tables with Fig. S4, the
    protocols of the selected designs and the viewer's replays."""
    c = f"{WS}/cycle{cycle}"
    return [
        f"{c}/champions/champions.csv",
        f"{c}/robustness/robustness.csv",
        f"{c}/build_filter/build_filter.csv",
        f"{c}/protocols/protocols.done",
        f"{c}/viewer/trajectories",
    ]


def final_outputs():
    """Targets of `rule all`: cycles 1..config['cycles']. A cycle whose lab
    data is in also runs the transferability filter and writes
    constraints.yaml (+ next_cycle.yaml); cycle N+1 needs cycle N's
    constraints, so the workflow stops cleanly at the first cycle still
    waiting for the lab and says so."""
    targets = []
    for cycle in range(1, CYCLES + 1):
        targets += cycle_outputs(cycle)
        if _lab_cycle_ready(cycle):
            targets += transfer_targets(cycle) + [f"{WS}/cycle{cycle}/transfer/next_cycle.yaml"]
        else:
            nxt = "" if cycle == CYCLES else f"; cycle {cycle + 1} (of {CYCLES}) waits for it"
            print(f"xenoloop: cycle {cycle} ends at its protocols ({WS}/cycle{cycle}/protocols/): "
                  f"waiting for lab data in lab_data/cycle{cycle}/ (layout: lab_data/README.md){nxt}",
                  file=sys.stderr)
            break
    return targets
