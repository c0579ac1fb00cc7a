rule simulate_example:
    """Simulate a shipped example design (S3)."""
    input:
        design="examples/designs/{name}.design.json",
    output:
        f"{WS}/examples/{{name}}.sim.json",
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/simulate_example/{name}.log",
    benchmark:
        "benchmarks/simulate_example/{name}.tsv"
    params:
        sim=simulator_args,
        settings=stage_settings(),
    threads: SIM_THREADS
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "xenoloop simulate {input.design} --settings {params.settings:q}{params.sim} > {output} 2> {log}"
