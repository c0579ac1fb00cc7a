rule robustness_filter:
    """S7.1: rank the run champions by their median score under phase noise:
    displacement, or a scene task's score (generator.task, thesis S10)."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
    output:
        table=f"{WS}/cycle{{cycle}}/robustness/robustness.csv",
        copies=f"{WS}/cycle{{cycle}}/robustness/robustness_copies.csv",
        plot=report(
            f"{WS}/cycle{{cycle}}/robustness/robustness.png",
            caption="../report/robustness.rst",
            category="2. Robustness filter",
            subcategory="cycle {cycle}",
        ),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/robustness_filter/cycle{cycle}.log",
    benchmark:
        "benchmarks/robustness_filter/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        sim=simulator_args,
        settings=stage_settings("robustness", "generator"),
    threads: SIM_THREADS
    resources:
        mem_mb=2000,
        runtime=120,
    shell:
        "xenoloop robustness {input.designs} --out {output.table} --copies-out {output.copies}"
        " --plot {output.plot} --settings {params.settings:q}{params.sim} 2> {log}"


checkpoint build_filter:
    """S7.2 / Fig. S4: judge B1-B3 in robustness order, select, re-orient."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
        robustness=rules.robustness_filter.output.table,
        constraints=previous_cycle_constraints,
    output:
        table=f"{WS}/cycle{{cycle}}/build_filter/build_filter.csv",
        details=f"{WS}/cycle{{cycle}}/build_filter/build_filter.json",
        figure=report(
            f"{WS}/cycle{{cycle}}/build_filter/fig_s4.png",
            caption="../report/fig_s4.rst",
            category="3. Build filter",
            subcategory="cycle {cycle}",
        ),
        markdown=f"{WS}/cycle{{cycle}}/build_filter/fig_s4.md",
        selected=directory(f"{WS}/cycle{{cycle}}/build_filter/selected"),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/build_filter/cycle{cycle}.log",
    benchmark:
        "benchmarks/build_filter/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        settings=stage_settings("build_filter"),
        constraints=constraints_arg,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "xenoloop build-filter {input.designs} --robustness {input.robustness}"
        " --out {output.table} --details {output.details} --figure {output.figure}"
        " --markdown {output.markdown} --selected-dir {output.selected}"
        " --settings {params.settings:q}{params.constraints} 2> {log}"
