# S10.4 collective behaviour (docs/tasks.md): designs are evolved for locomotion, then five of the
# fastest champions (cycled when fewer) are simulated together amid a 15x15 lattice of 2x2x1
# debris and scored by the aggregation measure (results/tasks/aggregation/cycle1/task/).
# S10.4: "individually evolved designs can be evaluated together at a later stage ... The latter
# method was implemented." A quick budget for 2 cores; the paper's in comments.
# Use: snakemake --cores 2 --configfile config/tasks/aggregation.yaml
workspace: results/tasks/aggregation
generator:
  task: aggregation
  runs: 2                   # paper: five of the 100 second-pass locomotion champions (Fig. S3)
  generations: 6            # paper 1000
  population: 6             # paper 50
  seconds: 2.0              # evolution (locomotion); paper 10 (S5.2)
  settle: 1.0
  task_seconds: 60.0        # the collective replay: debris piles up over a minute (aggregation 0.04 at
                            # 10 s, 0.11 at 30 s, 0.14 at 60 s for five wave bars; this config's champions: 0.11, 30 s wall)
robustness:
  copies: 2                 # paper 20
  seconds: 2.0
transfer:
  lab_dir: lab_data/tasks/aggregation   # no lab data for this task yet: the cycle ends at its protocols
