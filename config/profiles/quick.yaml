# quick profile: a meaningful design cycle on 2 cores in minutes.
# Use: snakemake --cores 2 --configfile config/profiles/quick.yaml
# An overlay on config/config.yaml, which alone holds the quick budget (runs,
# generations, population); this makes the filters cheaper still.
generator:                  # thesis S4, S5 (stages/evolve.py)
  build_constraints: [B1, B2, B3]   # evolve only designs the build filter (S7.2) passes

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 4                 # paper 20
