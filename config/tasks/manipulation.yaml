# S10.1 object manipulation (docs/tasks.md): maximise the planar displacement of a free 2x2x2
# object beside the design. A quick budget for 2 cores (a few minutes); the paper's in comments.
# Use: snakemake --cores 2 --configfile config/tasks/manipulation.yaml
workspace: results/tasks/manipulation
generator:
  task: manipulation
  runs: 2                   # paper 16
  generations: 6            # paper 1000
  population: 6             # paper 50
  lattice: [8, 8, 7]        # S10.1: the 8x8x7 workspace
  phase_mode: random        # S10.1: "passive and randomly-actuating building blocks" (pass 2)
  seconds: 3.0              # paper 30 (S10.1: "instead of 10 sec", so falling onto the object does not win)
  settle: 1.0
  task_seconds: null        # the replay and the champions' re-simulation: the thesis's 30 s
robustness:
  copies: 2                 # paper 20
  seconds: 3.0              # the generator's time: each copy scored in the manipulation scene (S7.1, S10.1)
transfer:
  lab_dir: lab_data/tasks/manipulation   # no lab data for this task yet: the cycle ends at its protocols
