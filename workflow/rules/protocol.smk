# Realizability generator (thesis 7.4, S8, Fig. S6, Tables S1-S3): one lab
# protocol (PDF + CSVs + lab-data templates) per design the build filter
# selected. Thin shell around `xenoloop protocol`; lab constants live in
# protocols/ (config: protocol.constants).
import shlex


def _protocol_args():
    c = config.get("protocol", {}) or {}
    args = ""
    for key, flag in (("constants", "--constants"), ("body_length_um", "--body-length-um"),
                      ("upsample", "--upsample"), ("organisms", "--organisms")):
        if c.get(key) is not None:
            args += f" {flag}={shlex.quote(str(c[key]))}"
    return args + (" --force" if c.get("force", False) else "")


def _protocol_out(wildcards, output):
    """The protocol directory (parent of protocol.pdf)."""
    return str(Path(output.pdf).parent)


def protocol_targets(wildcards):
    """protocol.pdf of every design selected by the build filter for
    cycle {cycle} (data-dependent: waits for the build_filter checkpoint)."""
    sel = checkpoints.build_filter.get(cycle=wildcards.cycle).output.selected
    names = sorted(glob_wildcards(f"{sel}/{{design}}.design.json").design)
    return [f"{WS}/cycle{wildcards.cycle}/protocols/{n}/protocol.pdf" for n in names]


rule protocol:
    """7.4 / S8: layering + cautery protocol for one selected design."""
    input:
        design=f"{WS}/cycle{{cycle}}/build_filter/selected/{{design}}.design.json",
        build_filter=f"{WS}/cycle{{cycle}}/build_filter/build_filter.csv",
    output:
        pdf=f"{WS}/cycle{{cycle}}/protocols/{{design}}/protocol.pdf",
        layers=f"{WS}/cycle{{cycle}}/protocols/{{design}}/layers.csv",
        cuts=f"{WS}/cycle{{cycle}}/protocols/{{design}}/cuts.csv",
        schedule=f"{WS}/cycle{{cycle}}/protocols/{{design}}/schedule.csv",
        reagents=f"{WS}/cycle{{cycle}}/protocols/{{design}}/reagents.csv",
        budget=f"{WS}/cycle{{cycle}}/protocols/{{design}}/budget.csv",
        templates=directory(f"{WS}/cycle{{cycle}}/protocols/{{design}}/lab_templates"),
    log:
        "logs/protocol/cycle{cycle}/{design}.log",
    benchmark:
        "benchmarks/protocol/cycle{cycle}/{design}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        design=r"[^/]+",
    params:
        out=_protocol_out,
        args=_protocol_args(),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "xenoloop protocol {input.design} --out {params.out} --build-filter {input.build_filter}"
        " --cycle {wildcards.cycle}{params.args} 2> {log}"


rule protocols:
    """All protocols of cycle {cycle}; touches a marker listing them."""
    input:
        protocol_targets,
    output:
        f"{WS}/cycle{{cycle}}/protocols/protocols.done",
    log:
        "logs/protocols/cycle{cycle}.log",
    wildcard_constraints:
        cycle=r"\d+",
    threads: 1
    resources:
        mem_mb=200,
        runtime=1,
    shell:
        "printf '%s\\n' {input} > {output} 2> {log}"
