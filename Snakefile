# xenoloop workflow entry point (thesis ch. 7, Fig. 7.1 / S1).
# Thin: config, validation and helpers live in workflow/rules/common.smk;
# each stage's rules live in workflow/rules/<stage>.smk.
from pathlib import Path

from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"


# stage modules, included in loop order when present
for _smk in STAGE_RULE_FILES:
    if Path(workflow.basedir, _smk).exists():

        include: _smk


onstart:
    # compile the simulator once (or load it from numba's cache) before jobs
    # start in parallel, so that they do not each compile it
    if (config.get("simulator") or {}).get("backend", "auto") != "numpy":
        from pipeline.sim.backend import numba_available

        if numba_available():
            from pipeline.sim.numba_engine import warm_up

            print(f"xenoloop: simulator ready ({warm_up():.1f} s: compiled or loaded from numba's cache)",
                  file=sys.stderr)


rule all:
    default_target: True
    input:
        final_outputs(),


onsuccess:
    print_cycle_summary()
