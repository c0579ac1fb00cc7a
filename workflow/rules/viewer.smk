# Viewer data (DESIGN.md "Look and feel"): replays of a cycle's candidates
# for `xenoloop view` (upright + inverted, S9.1; optional noisy runs).
#
# Prepare and open:
#   snakemake --cores 2 results/cycle1/viewer/trajectories
#   xenoloop view results            # prints http://127.0.0.1:8080/ ; Ctrl-C stops it
# The viewer also works without this rule (replays can be simulated on demand
# from the page); it only picks the files up from results/cycle{N}/viewer/.
# Serving is interactive, so it is not a rule.


def _viewer_args():
    c = config.get("viewer", {})
    args = f" --which {c.get('which', 'champions')} --rate {c.get('rate_hz', 30.0)}"
    if c.get("seconds") is not None:
        args += f" --sim-seconds {c['seconds']}"
    if int(c.get("noisy", 0) or 0) > 0:
        args += f" --noisy {int(c['noisy'])} --sigma {c.get('sigma', 1.2566370614359172)} --seed {c.get('seed', 1)}"
    return args


rule viewer_trajectories:
    """Simulate each candidate of cycle {cycle} upright and inverted (record 30 Hz)."""
    input:
        designs=f"{WS}/cycle{{cycle}}/champions/designs",
        build_filter=f"{WS}/cycle{{cycle}}/build_filter/build_filter.csv",
    output:
        trajectories=directory(f"{WS}/cycle{{cycle}}/viewer/trajectories"),
    log:
        "logs/viewer_trajectories/cycle{cycle}.log",
    benchmark:
        "benchmarks/viewer_trajectories/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        cycle_dir=f"{WS}/cycle{{cycle}}",
        env=config.get("environment", "water"),
        args=_viewer_args(),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=60,
    shell:
        "xenoloop view {params.cycle_dir} --prepare {output.trajectories} --env {params.env}"
        "{params.args} > {log} 2>&1"
