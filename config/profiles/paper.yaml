# paper profile: the published scale (thesis S5.1, S5.3) for a cluster.
# Use: snakemake --configfile config/profiles/paper.yaml --executor slurm --jobs 100
# Each stage owns its own section here, as in config/config.yaml.
generator:                  # thesis S4, S5 (stages/evolve.py)
  runs: 100                 # seeds 1..100 (S5.1)
  base_seed: 0              # seed = run number (S5.1)
  build_constraints: []     # the thesis: unconstrained evolution, the build filter judges afterwards (S7.2)
  warm_start: false
  generations: 1000
  population: 50
  n_random: 1
  checkpoint_every: 10
  lattice: [8, 8, 7]
  phase_mode: random        # pass 2 (S6); pass 1 used cppn with min_fill 0.25
  objectives: [{name: displacement, sense: max}, {name: age, sense: min}, {name: contractile, sense: min}]
  min_fill: 0.5
  min_contractile: 1
  seconds: 10.0
  settle: 1.0
  max_neutral_tries: 1500

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 20                # seeds 1..20
  sigma: 0.4pi
  seconds: 10.0

build_filter:               # thesis S7.2 (stages/build_filter.py)
  min_gap_um: 100.0
  body_length_um: 850.0
  passive_threshold: 0.5
  select: 1
  fallback: none            # the paper: only designs that pass B1-B3 are built

transfer:                   # thesis S9.1
  runs: 25                  # noisy silico runs per orientation
  seconds: 60.0             # 18750 steps
