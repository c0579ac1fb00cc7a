# S10.2 object transport (docs/tasks.md): maximise the displacement of a 2x2x2 pill carried in a
# 4x4x4 pouch, masked out of every design. A quick budget for 2 cores; the paper's in comments.
# Use: snakemake --cores 2 --configfile config/tasks/transport.yaml
workspace: results/tasks/transport
generator:
  task: transport
  runs: 2                   # paper 16
  generations: 6            # paper 350 (Fig. S13: the run 8 champion at 350 generations)
  population: 6             # paper 50
  lattice: [10, 10, 9]      # S10.2: "a slightly larger, 10 x 10 x 9 workspace"
  phase_mode: random        # S10.2: all other constraints as the second pass for locomotion
  seconds: 2.0              # paper 10 (S10.2: "reverted back to 10 sec")
  settle: 1.0
  task_seconds: null        # the replay and the champions' re-simulation: the thesis's 10 s
robustness:
  copies: 2                 # paper 20
  seconds: 2.0              # the generator's time: each copy scored in the task's scene (S7.1, S10)
transfer:
  lab_dir: lab_data/tasks/transport   # no lab data for this task yet: the cycle ends at its protocols
