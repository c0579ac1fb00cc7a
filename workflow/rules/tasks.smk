# The S10 applications (docs/tasks.md): with generator.task other than
# locomotion, each cycle's champions are replayed in their task's scene
# (stages/task.py): results/cycle{N}/task/{task.csv, task.png, summary.json,
# scenes/, trajectories/}. For aggregation the champions were evolved for
# locomotion and are scored together amid the debris here (S10.4: "evaluated
# together at a later stage in the pipeline").
# TASK, task_targets and _task_histories live in workflow/rules/common.smk.

rule task_replay:
    """S10: the champions in their task's scene (the collective scene for
    aggregation): scores, scene files, trajectories and the task figure."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
        histories=_task_histories,
    output:
        table=f"{WS}/cycle{{cycle}}/task/{TASK}.csv",
        summary=f"{WS}/cycle{{cycle}}/task/summary.json",
        figure=report(
            f"{WS}/cycle{{cycle}}/task/{TASK}.png",
            caption="../report/task.rst",
            category="1. Generator",
            subcategory="cycle {cycle}",
        ),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/task_replay/cycle{cycle}.log",
    benchmark:
        "benchmarks/task_replay/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        sim=simulator_args,
        out=output_ancestor("table"),
        settings=stage_settings("generator", "build_filter"),
    threads: SIM_THREADS
    resources:
        mem_mb=2000,
        runtime=30,
    shell:
        "xenoloop task {input.designs} --out {params.out} --settings {params.settings:q}"
        " --history {input.histories}{params.sim} 2> {log}"
