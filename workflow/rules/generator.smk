# Generator (thesis S4, S5.1): independent AFPO runs as separate jobs over a
# `seed` wildcard (1..generator.runs), then one job that gathers the run
# champions for the robustness filter (workflow/rules/filters.smk):
#   results/cycle{N}/generator/run{seed}/{champion.design.json,history.csv,fitness.png,checkpoint/}
#   results/cycle{N}/champions/{champions.csv,designs/c{N}-r{seed:03d}.design.json}
# Runs checkpoint into run{seed}/checkpoint/ (not a declared output, so a killed
# or re-triggered job resumes there instead of starting again). Cycle N > 1
# reads the constraints the transfer stage wrote in cycle N-1.
import json


def _generator_settings():
    """The generator section of the effective config (profiles and --config
    included) as JSON for `xenoloop evolve --config-json`."""
    gen = dict(config.get("generator", {}))
    gen.setdefault("environment", config.get("environment", "water"))
    return json.dumps(gen, sort_keys=True)


def _generator_runs():
    return list(range(1, int(config.get("generator", {}).get("runs", 1)) + 1))


def _generator_constraints(wildcards):
    cycle = int(wildcards.cycle)
    return [f"{WS}/cycle{cycle - 1}/transfer/constraints.yaml"] if cycle > 1 else []


def _generator_constraints_arg(wildcards, input):
    return f" --constraints {input.constraints}" if input.constraints else ""


def _generator_run_dir(wildcards):
    return f"{WS}/cycle{wildcards.cycle}/generator/run{wildcards.seed}"


def _generator_runtime(wildcards):
    """Minutes: generations x (population + 1) x ~450 voxels x steps at
    1e6 voxel-steps/s, doubled. bench/bench_generator.py measured 0.65e6 on
    one core (paper generation: 108.7 s, i.e. 30 h per 1000 generations), so
    the margin is ~1.5x; a job killed at its time limit resumes from its
    checkpoint when restarted."""
    g = config.get("generator", {})
    steps = (float(g.get("seconds", 10.0)) + float(g.get("settle", 1.0))) / 0.0032
    sec = (int(g.get("generations", 1000)) + 1) * (int(g.get("population", 50)) + 1) * 450 * steps / 1e6
    return max(10, int(2 * sec / 60))


def _generator_champions(wildcards):
    return expand(
        f"{WS}/cycle{wildcards.cycle}/generator/run{{seed}}/champion.design.json",
        seed=_generator_runs(),
    )


rule evolve_run:
    """S5.1: one independent AFPO trial (seed = run number)."""
    input:
        constraints=_generator_constraints,
    output:
        champion=f"{WS}/cycle{{cycle}}/generator/run{{seed}}/champion.design.json",
        history=f"{WS}/cycle{{cycle}}/generator/run{{seed}}/history.csv",
        plot=f"{WS}/cycle{{cycle}}/generator/run{{seed}}/fitness.png",
    log:
        "logs/evolve_run/cycle{cycle}/run{seed}.log",
    benchmark:
        "benchmarks/evolve_run/cycle{cycle}/run{seed}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        seed=r"\d+",
    params:
        settings=_generator_settings(),
        constraints=_generator_constraints_arg,
        out=_generator_run_dir,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=_generator_runtime,
    shell:
        "xenoloop evolve --seed {wildcards.seed} --cycle {wildcards.cycle} --out {params.out}"
        " --config-json {params.settings:q}{params.constraints} 2> {log}"


rule gather_champions:
    """Collect every run's champion for the robustness filter (S7.1)."""
    input:
        champions=_generator_champions,
    output:
        table=f"{WS}/cycle{{cycle}}/champions/champions.csv",
        designs=directory(f"{WS}/cycle{{cycle}}/champions/designs"),
    log:
        "logs/gather_champions/cycle{cycle}.log",
    benchmark:
        "benchmarks/gather_champions/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        out=f"{WS}/cycle{{cycle}}/champions",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "xenoloop champions {input.champions} --cycle {wildcards.cycle} --out {params.out} 2> {log}"


rule algorithm_check:
    """S5.4 / Fig. S17A: AFPO vs the enumerated optimum in a 2x2x2 workspace
    (an optional target: snakemake results/algorithm_check/summary.json)."""
    output:
        summary=f"{WS}/algorithm_check/summary.json",
        plot=f"{WS}/algorithm_check/algorithm_check.png",
        curves=f"{WS}/algorithm_check/curves.csv",
    log:
        "logs/algorithm_check/algorithm_check.log",
    benchmark:
        "benchmarks/algorithm_check/algorithm_check.tsv"
    params:
        out=f"{WS}/algorithm_check",
        env=config.get("environment", "water"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=60,
    shell:
        "xenoloop algorithm-check --out {params.out} --env {params.env} 2> {log}"
