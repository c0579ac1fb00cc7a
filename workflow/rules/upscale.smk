rule upscale_filter:
    """S11 / Fig. S18: the best-ranked designs that pass the build filter,
    re-expressed on K-times finer lattices and simulated at each, with
    Spearman's rho between the coarse and fine rankings (optional:
    upscale.top > 0)."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
        build_filter=f"{WS}/cycle{{cycle}}/build_filter/build_filter.csv",
    output:
        ranks=report(
            f"{WS}/cycle{{cycle}}/upscale/ranks.md",
            caption="../report/upscale.rst",
            category="3. Build filter",
            subcategory="cycle {cycle}",
        ),
        table=f"{WS}/cycle{{cycle}}/upscale/ranks.csv",
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/upscale_filter/cycle{cycle}.log",
    benchmark:
        "benchmarks/upscale_filter/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        sim=simulator_args,
        out=output_ancestor("table"),
        settings=stage_settings("upscale"),
    threads: SIM_THREADS
    resources:
        mem_mb=2000,
        runtime=60,
    shell:
        "xenoloop upscale {input.designs} --build-filter {input.build_filter} --out {params.out}"
        " --settings {params.settings:q}{params.sim} 2> {log}"
