rule protocol:
    """7.4 / S8: layering + cautery protocol for one selected design."""
    input:
        design=f"{WS}/cycle{{cycle}}/build_filter/selected/{{design}}.design.json",
        build_filter=f"{WS}/cycle{{cycle}}/build_filter/build_filter.csv",
        constraints=previous_cycle_constraints,
    output:
        pdf=report(
            f"{WS}/cycle{{cycle}}/protocols/{{design}}/protocol.pdf",
            caption="../report/protocol.rst",
            category="4. Protocols",
            subcategory="cycle {cycle}",
        ),
        layers=f"{WS}/cycle{{cycle}}/protocols/{{design}}/layers.csv",
        cuts=f"{WS}/cycle{{cycle}}/protocols/{{design}}/cuts.csv",
        schedule=f"{WS}/cycle{{cycle}}/protocols/{{design}}/schedule.csv",
        reagents=f"{WS}/cycle{{cycle}}/protocols/{{design}}/reagents.csv",
        budget=f"{WS}/cycle{{cycle}}/protocols/{{design}}/budget.csv",
        templates=directory(f"{WS}/cycle{{cycle}}/protocols/{{design}}/lab_templates"),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/protocol/cycle{cycle}/{design}.log",
    benchmark:
        "benchmarks/protocol/cycle{cycle}/{design}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        design=r"[^/]+",
    params:
        out=_protocol_out,
        settings=stage_settings("protocol"),
        constraints=constraints_arg,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "xenoloop protocol {input.design} --out {params.out} --build-filter {input.build_filter}"
        " --cycle {wildcards.cycle} --settings {params.settings:q}{params.constraints} 2> {log}"


rule protocols:
    """All protocols of cycle {cycle}; touches a marker listing them."""
    input:
        protocol_targets,
    output:
        f"{WS}/cycle{{cycle}}/protocols/protocols.done",
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/protocols/cycle{cycle}.log",
    benchmark:
        "benchmarks/protocols/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    threads: 1
    resources:
        mem_mb=200,
        runtime=1,
    shell:
        "printf '%s\\n' {input} > {output} 2> {log}"
