# A tiny configuration for CI, in the manner of the Snakemake workflow
# catalog's .test/ folder: the whole design cycle's graph at toy size, so
# `snakemake --lint` and a dry run check every rule quickly
# (tests/test_workflow_lint.py):
#   snakemake -n --cores 2 --configfile .test/config/config.yaml
# It is layered over config/config.yaml (the Snakefile's configfile); only
# the budget is smaller. Every key is described in docs/settings-reference.md.
workspace: .test/results
cycles: 1
environment: water
simulator:
  backend: numpy            # no compile step in CI
  threads: 1

generator:                  # thesis S4, S5
  runs: 2                   # paper 100
  generations: 2            # paper 1000
  population: 4             # paper 50
  checkpoint_every: 1
  seconds: 0.5              # paper 10
  settle: 0.2               # paper 1

robustness:                 # thesis S7.1
  copies: 2                 # paper 20
  seconds: 0.5

transfer:                   # thesis S9
  runs: 2                   # paper 25
  seconds: 1.0              # paper 60

upscale:                    # thesis S11: one champion on a 2x finer lattice
  top: 1
  factors: [2]
