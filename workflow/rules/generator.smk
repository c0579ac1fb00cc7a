rule evolve_run:
    """S5.1: one independent AFPO trial (seed = run number)."""
    input:
        constraints=previous_cycle_constraints,
        warm=_generator_warm,
    output:
        champion=f"{WS}/cycle{{cycle}}/generator/run{{seed}}/champion.design.json",
        history=f"{WS}/cycle{{cycle}}/generator/run{{seed}}/history.csv",
        plot=report(
            f"{WS}/cycle{{cycle}}/generator/run{{seed}}/fitness.png",
            caption="../report/fitness.rst",
            category="1. Generator",
            subcategory="cycle {cycle}",
        ),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/evolve_run/cycle{cycle}/run{seed}.log",
    benchmark:
        "benchmarks/evolve_run/cycle{cycle}/run{seed}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        seed=r"\d+",
    params:
        sim=simulator_args,
        settings=stage_settings("generator", "build_filter"),
        constraints=constraints_arg,
        warm=_generator_warm_arg,
        out=_generator_run_dir,
    threads: SIM_THREADS
    resources:
        mem_mb=2000,
        runtime=_generator_runtime,
    shell:
        "xenoloop evolve --seed {wildcards.seed} --cycle {wildcards.cycle} --out {params.out}"
        " --settings {params.settings:q}{params.constraints}{params.warm}{params.sim} 2> {log}"


rule gather_champions:
    """Collect every run's champion for the robustness filter (S7.1), each
    re-simulated for the paper's 10 s evaluation (S5.2) beside its score
    (a scene task's cycle: in its task's scene for the thesis's time, S10)."""
    input:
        champions=_generator_champions,
    output:
        table=f"{WS}/cycle{{cycle}}/champions/champions.csv",
        designs=directory(f"{WS}/cycle{{cycle}}/champions/designs"),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/gather_champions/cycle{cycle}.log",
    benchmark:
        "benchmarks/gather_champions/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        sim=simulator_args,
        out=f"{WS}/cycle{{cycle}}/champions",
        settings=stage_settings("generator"),
    threads: SIM_THREADS
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "xenoloop champions {input.champions} --cycle {wildcards.cycle} --out {params.out} --settings {params.settings:q}{params.sim} 2> {log}"


rule algorithm_check:
    """S5.4 / Fig. S17A: AFPO vs the enumerated optimum in a 2x2x2 workspace
    (an optional target: snakemake results/algorithm_check/summary.json)."""
    output:
        summary=f"{WS}/algorithm_check/summary.json",
        plot=f"{WS}/algorithm_check/algorithm_check.png",
        curves=f"{WS}/algorithm_check/curves.csv",
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/algorithm_check/algorithm_check.log",
    benchmark:
        "benchmarks/algorithm_check/algorithm_check.tsv"
    params:
        sim=simulator_args,
        out=output_ancestor("summary"),
        settings=stage_settings(),
    threads: SIM_THREADS
    resources:
        mem_mb=2000,
        runtime=60,
    shell:
        "xenoloop algorithm-check --out {params.out} --settings {params.settings:q}{params.sim} 2> {log}"
