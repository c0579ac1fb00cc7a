# xenoloop workflow configuration (quick profile by default).
# Every number the thesis fixes is a named value here, with the paper's
# value in config/profiles/paper.yaml. Sections are owned by their stage.
workspace: results          # where results/cycle{N}/... are written
cycles: 1                   # design-manufacture cycles to run
environment: water          # land | water | path to an environment file

generator:                  # thesis S4, S5 (stages/evolve.py)
  runs: 4                   # independent runs (seeds 1..runs); paper 100
  generations: 8            # paper 1000
  population: 12            # paper 50
  checkpoint_every: 2
  phase_mode: random        # random (pass 2, S6) | cppn (pass 1)
  objectives: [{name: displacement, sense: max}, {name: age, sense: min}, {name: contractile, sense: min}]
  min_fill: 0.5             # pass 2 validity: >= 50 % of cells filled
  min_contractile: 1
  seconds: 10.0             # evaluation time (s); paper 10
  settle: 1.0

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 20                # noisy copies per design, seeds first_seed..first_seed+copies-1
  first_seed: 1
  sigma: 0.4pi              # phase noise s.d. (rad): a number or an expression like 0.4pi
  seed_mode: common         # common: copy k uses seed k for every design (paper) | design: seed from (k, id)
  clip: true                # clip noisy phases to [phase_min, phase_max]
  phase_min: -pi/2
  phase_max: pi/2
  seconds: 10.0             # evaluation time (s) of every copy; paper 10
  settle: null              # settle time (s); null = environment default (1 s)

build_filter:               # thesis S7.2 (stages/build_filter.py)
  min_gap_um: 100.0         # B2: smallest stable concavity (Fig. S7)
  body_length_um: 850.0     # B2: organism length after 4 days, over the design's longest axis
  min_gap_voxels: null      # B2: fixed minimal gap width (voxels); null = from the two lengths (2 for 8 voxels)
  gap_rule: box             # B2: box (every empty cell fits an empty w-cube) | axis (axis runs only)
  enclosed_cavities: true   # B2: enclosed cavities fail
  passive_threshold: 0.5    # B3: passive fraction must be strictly above this
  select: 1                 # how many passing designs to select for build (first in robustness order)

protocol: {}                # thesis 7.4, S8 (stages/protocol.py); lab constants in protocols/

transfer:                   # thesis S9 (stages/transfer.py)
  runs: 25
  seconds: 60.0
  sigma: 1.2566370614359172
  smooth_sigma_s: 30.0
