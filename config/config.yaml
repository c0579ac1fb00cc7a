# xenoloop workflow configuration (quick profile by default).
# This file sets only what differs from the defaults, or what a user is
# expected to edit. Every key's one default (the paper's value, thesis S4-S11)
# lives in the dataclass of the library module that reads its section
# (pipeline/sections.py lists them; the schema workflow/schemas/config.schema.yaml
# repeats them, checked equal by tests/test_settings.py; the generated reference
# is docs/settings-reference.md). How settings reach a stage: docs/settings.md.
# config/profiles/paper.yaml restores the published scale.
workspace: results          # where results/cycle{N}/... are written
cycles: 1                   # design-manufacture cycles to run
environment: water          # land | water | path to an environment file
simulator:                  # every stage that simulates (docs/simulator.md)
  backend: auto             # auto (numba when installed, else numpy) | numba (compiled) | numpy (reference)
  threads: 1                # threads per simulating job; null = the cores Snakemake gives the run
                            #   (--cores), at most the CPUs the process may use. The quick cycle's
                            #   runs are independent jobs, and each spends about half its time in
                            #   Python outside the simulator, so one thread per job and as many jobs
                            #   as cores keeps the cores busiest. Results do not depend on it

generator:                  # thesis S4, S5 (stages/evolve.py; keys in pipeline/evolve/config.py)
  runs: 4                   # independent runs r = 1..runs (seed base_seed + r); paper 100
  generations: 30           # paper 1000
  population: 12            # paper 50 (+50 children +1 random = 101 before selection)
  checkpoint_every: 2       # generations between checkpoints; paper profile 10
  seconds: 2.0              # evaluation time (s); paper 10 (S5.2)
  build_constraints: [B1, B2, B3]  # build filter conditionals (S7.2) evolution respects; [] = thesis (paper profile)
  # algorithm: afpo         # afpo (S5.1) | pgpe | pgpe-restart: the policy-gradient baseline (S5.5, Fig. S16)
  # warm_start: false       # cycle N > 1: start from cycle N-1's champions

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 8                 # noisy copies per design (seeds first_seed..); paper 20
  seconds: 2.0              # evaluation time (s) of every copy, as the quick generator's; paper 10

build_filter:               # thesis S7.2 (stages/build_filter.py; keys in pipeline/filters/settings.py)
  fallback: top             # none: the paper's rule (select only passing designs) | top: if none pass,
                            #   pass on the best-ranked one anyway, its protocol stamped "not buildable"

protocol:                   # thesis 7.4, S8 (stages/protocol.py); lab constants in protocols/
  constants: protocols      # protocols/ dir (or a lab_constants.yaml); a lab edits those files
  # build_method: stacked   # stacked (the default) | dissociated (S8.2); cycle N > 1 reads
                            #   cycle N-1's transfer/constraints.yaml, whose protocol.* keys (rule S1)
                            #   override this section, as its build_filter.* keys override build_filter

transfer:                   # thesis 7.4, S9 (stages/transfer.py); lab data layout: lab_data/README.md
  lab_dir: lab_data         # lab data root; cycle N is read from {lab_dir}/cycle{N}
  designs: [examples/designs]   # extra design folders/files searched for the ids in metadata.yaml
  from_build_filter: true   # also search results/cycle{N}/build_filter/selected (runs the cycle's filters first)
  runs: 10                  # noisy silico runs per orientation; paper 25 (S9.1)
  seconds: 20.0             # silico evaluation time (s); paper 60 (18750 steps)

upscale:                    # thesis S11, Fig. S18 (stages/upscale.py): the upscaling filter
  factors: [2]              # refinement factors K (same physical size, voxel L/K); paper Fig. S18: 2 3
  # top: 0                  # the N best-ranked champions passing B1-B3 to upscale; 0 = off

# viewer:                   # xenoloop view (stages/view.py; keys in pipeline/viewer/prepare.py)
#   which: champions        # champions (all) | selected | passing: whose replays to precompute
#   noisy: 0                # extra noisy runs (S9.1 phase noise N(0, (0.4 pi)^2))
