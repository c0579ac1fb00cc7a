# quick profile: a meaningful design cycle on 2 cores in minutes.
# Use: snakemake --cores 2 --configfile config/profiles/quick.yaml
# Each stage owns its own section here, as in config/config.yaml.
generator:                  # thesis S4, S5 (stages/evolve.py); the budget (runs, generations,
                            # population) is config/config.yaml's
  build_constraints: [B1, B2, B3]   # evolve only designs the build filter (S7.2) passes
  build_mode: validity
  seconds: 2.0
  settle: 1.0

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 4                 # paper 20
  seconds: 2.0              # same evaluation time as the quick generator
