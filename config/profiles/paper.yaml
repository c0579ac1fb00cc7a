# paper profile: the published scale (thesis S5.1, S5.3) for a cluster.
# Use: snakemake --configfile config/profiles/paper.yaml --executor slurm --jobs 100
# An overlay on config/config.yaml: it resets the keys config.yaml sets to the
# quick scale back to the paper's values, which are the defaults
# (docs/settings.md); every other key already has the paper's value.
generator:                  # thesis S4, S5 (stages/evolve.py)
  runs: 100                 # seeds 1..100 (S5.1)
  generations: 1000
  population: 50
  checkpoint_every: 10
  seconds: 10.0             # S5.2
  build_constraints: []     # the thesis: unconstrained evolution, the build filter judges afterwards (S7.2)

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 20                # seeds 1..20
  seconds: 10.0

build_filter:               # thesis S7.2 (stages/build_filter.py)
  fallback: none            # the paper: only designs that pass B1-B3 are built

transfer:                   # thesis S9.1
  runs: 25                  # noisy silico runs per orientation
  seconds: 60.0             # 18750 steps

upscale:                    # thesis S11, Fig. S18
  factors: [2, 3]
