# quick profile: a meaningful design cycle on 2 cores in minutes.
# Use: snakemake --cores 2 --configfile config/profiles/quick.yaml
# Each stage owns its own section here, as in config/config.yaml.
generator:                  # thesis S4, S5 (stages/evolve.py)
  runs: 4
  generations: 10
  population: 12
  checkpoint_every: 2
  seconds: 2.0
  settle: 1.0

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 4                 # paper 20
  seconds: 2.0              # same evaluation time as the quick generator
