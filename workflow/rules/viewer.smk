rule viewer_trajectories:
    """Simulate each candidate of cycle {cycle} upright and inverted (record 30 Hz)."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
        build_filter=f"{WS}/cycle{{cycle}}/build_filter/build_filter.csv",
    output:
        trajectories=directory(f"{WS}/cycle{{cycle}}/viewer/trajectories"),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/viewer_trajectories/cycle{cycle}.log",
    benchmark:
        "benchmarks/viewer_trajectories/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        sim=simulator_args,
        cycle_dir=output_ancestor("trajectories", up=2),
        settings=stage_settings("viewer"),
    threads: SIM_THREADS
    resources:
        mem_mb=2000,
        runtime=60,
    shell:
        "xenoloop view {params.cycle_dir} --prepare {output.trajectories} --settings {params.settings:q}"
        "{params.sim} > {log} 2>&1"
