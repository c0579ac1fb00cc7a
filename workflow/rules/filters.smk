# Robustness filter (S7.1) and build filter (S7.2, Fig. S4), per cycle:
#   champions/designs/*.design.json -> robustness/robustness.csv
#   -> build_filter/build_filter.csv + fig_s4.{png,md} + selected/*.design.json
# Thin shells around `xenoloop robustness` and `xenoloop build-filter`.
# The champions directory is the generator's output (workflow/rules/generator.smk).
import shlex


def _filters_opt(section, key, flag):
    """' --flag=value' when config[section][key] is set, else ''."""
    value = config.get(section, {}).get(key)
    if value is None:
        return ""
    return f" {flag}={shlex.quote(str(value))}"


def _robustness_args():
    c = config.get("robustness", {})
    args = (
        _filters_opt("robustness", "copies", "--copies")
        + _filters_opt("robustness", "first_seed", "--first-seed")
        + _filters_opt("robustness", "sigma", "--sigma")
        + _filters_opt("robustness", "seed_mode", "--seed-mode")
        + _filters_opt("robustness", "phase_min", "--phase-min")
        + _filters_opt("robustness", "phase_max", "--phase-max")
        + _filters_opt("robustness", "seconds", "--seconds")
        + _filters_opt("robustness", "settle", "--settle")
    )
    return args + ("" if c.get("clip", True) else " --no-clip")


def _build_filter_args():
    c = config.get("build_filter", {})
    args = (
        _filters_opt("build_filter", "min_gap_um", "--min-gap-um")
        + _filters_opt("build_filter", "body_length_um", "--body-length-um")
        + _filters_opt("build_filter", "min_gap_voxels", "--min-gap-voxels")
        + _filters_opt("build_filter", "gap_rule", "--gap-rule")
        + _filters_opt("build_filter", "passive_threshold", "--passive-threshold")
        + _filters_opt("build_filter", "select", "--select")
        + _filters_opt("build_filter", "fallback", "--fallback")
    )
    return args + ("" if c.get("enclosed_cavities", True) else " --no-enclosed-cavities")


def selected_designs(wildcards):
    """The designs the build filter selected for cycle {cycle}, sorted (for
    per-design fan-out downstream, e.g. the realizability stage)."""
    sel = checkpoints.build_filter.get(cycle=wildcards.cycle).output.selected
    names = sorted(glob_wildcards(f"{sel}/{{name}}.design.json").name)
    return [f"{sel}/{n}.design.json" for n in names]


rule robustness_filter:
    """S7.1: rank the run champions by median displacement under phase noise."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
    output:
        table=f"{WS}/cycle{{cycle}}/robustness/robustness.csv",
        copies=f"{WS}/cycle{{cycle}}/robustness/robustness_copies.csv",
        plot=f"{WS}/cycle{{cycle}}/robustness/robustness.png",
    log:
        "logs/robustness_filter/cycle{cycle}.log",
    benchmark:
        "benchmarks/robustness_filter/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        env=config.get("environment", "water"),
        args=_robustness_args(),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=120,
    shell:
        "xenoloop robustness {input.designs} --out {output.table} --copies-out {output.copies}"
        " --plot {output.plot} --env {params.env}{params.args} 2> {log}"


checkpoint build_filter:
    """S7.2 / Fig. S4: judge B1-B3 in robustness order, select, re-orient."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
        robustness=rules.robustness_filter.output.table,
    output:
        table=f"{WS}/cycle{{cycle}}/build_filter/build_filter.csv",
        details=f"{WS}/cycle{{cycle}}/build_filter/build_filter.json",
        figure=f"{WS}/cycle{{cycle}}/build_filter/fig_s4.png",
        markdown=f"{WS}/cycle{{cycle}}/build_filter/fig_s4.md",
        selected=directory(f"{WS}/cycle{{cycle}}/build_filter/selected"),
    log:
        "logs/build_filter/cycle{cycle}.log",
    benchmark:
        "benchmarks/build_filter/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        args=_build_filter_args(),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "xenoloop build-filter {input.designs} --robustness {input.robustness}"
        " --out {output.table} --details {output.details} --figure {output.figure}"
        " --markdown {output.markdown} --selected-dir {output.selected}{params.args} 2> {log}"
