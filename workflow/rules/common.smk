# Helpers shared by all rule modules (snakemake-workflow catalog style).
from pathlib import Path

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

EXAMPLE_DESIGNS = sorted(p.stem.replace(".design", "") for p in Path("examples/designs").glob("*.design.json"))


def final_outputs():
    """Targets of `rule all`; grows as stages are wired in (issue 8)."""
    return expand(f"{WS}/examples/{{name}}.sim.json", name=EXAMPLE_DESIGNS)
