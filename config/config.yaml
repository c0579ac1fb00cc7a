# xenoloop workflow configuration (quick profile by default).
# Every number the thesis fixes is a named value here, with the paper's
# value in config/profiles/paper.yaml. Sections are owned by their stage.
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
  base_seed: 0              # run r of cycle 1 uses seed base_seed + r; later cycles draw from (base_seed + r, cycle)
  build_constraints: [B1, B2, B3]  # build filter conditionals (S7.2) evolution respects; [] = thesis (paper profile)
  build_mode: validity      # validity: re-mutate a child that fails one | objective: failures are an AFPO objective
  warm_start: false         # cycle N > 1: start from cycle N-1's champions
  algorithm: afpo           # afpo (S5.1) | pgpe | pgpe-restart: the policy-gradient baseline (S5.5, Fig. S16)
  generations: 30           # paper 1000
  population: 12            # paper 50 (+50 children +1 random = 101 before selection)
  n_random: 1               # random individuals injected per generation (S5.1)
  checkpoint_every: 2       # generations between checkpoints
  lattice: [8, 8, 7]        # workspace (S2)
  phase_mode: random        # random (pass 2, S6) | cppn (pass 1, Fig. S2)
  objectives: [{name: displacement, sense: max}, {name: age, sense: min}, {name: contractile, sense: min}]
  min_fill: 0.5             # validity: >= 50 % of the 448 cells (pass 1: 0.25)
  min_contractile: 1        # validity: >= 1 contractile voxel
  seconds: 2.0              # evaluation time (s); paper 10 (S5.2)
  settle: 1.0               # settle under gravity (s); paper 1
  max_neutral_tries: 1500   # S4.1
  mutation_mode: accumulate # accumulate (thesis) | restart (published code)
  cppn_style: thesis        # thesis (inputs in [0,1]) | code ([-1,1], sigmoid outputs)
  ranking: fronts           # fronts (thesis) | count (published "Pareto level")
  tie_break: none           # none (thesis) | newer (published code)

robustness:                 # thesis S7.1 (stages/robustness.py)
  copies: 8                 # noisy copies per design (seeds first_seed..); paper 20
  first_seed: 1
  sigma: 0.4pi              # phase noise s.d. (rad): a number or an expression like 0.4pi
  seed_mode: common         # common: copy k uses seed k for every design (paper) | design: seed from (k, id)
  clip: true                # clip noisy phases to [phase_min, phase_max]
  phase_min: -pi/2
  phase_max: pi/2
  seconds: 2.0              # evaluation time (s) of every copy, as the quick generator's; paper 10
  settle: null              # settle time (s); null = environment default (1 s)

build_filter:               # thesis S7.2 (stages/build_filter.py)
  min_gap_um: 100.0         # B2: smallest stable concavity (Fig. S7)
  body_length_um: 850.0     # B2: organism length after 4 days, over the design's longest axis
  min_gap_voxels: null      # B2: fixed minimal gap width (voxels); null = from the two lengths (2 for 8 voxels)
  gap_rule: box             # B2: box (every empty cell fits an empty w-cube) | axis (axis runs only)
  enclosed_cavities: true   # B2: enclosed cavities fail
  passive_threshold: 0.5    # B3: passive fraction must be strictly above this
  select: 1                 # how many passing designs to select for build (first in robustness order)
  fallback: top             # none: the paper's rule (select only passing designs) | top: if none pass,
                            #   pass on the best-ranked one anyway, its protocol stamped "not buildable"

protocol:                   # thesis 7.4, S8 (stages/protocol.py); lab constants in protocols/
  constants: protocols      # protocols/ dir (or a lab_constants.yaml); a lab edits those files
  body_length_um: null      # null: scale.body_length_um from the constants (750 um at cutting, S7.2)
  upsample: null            # null: build.upsample (1 = cautery plan at design resolution)
  organisms: null           # null: donors.organisms_per_design (6, S9.1)
  force: false              # true: print stamped protocols even for designs that fail B1/B3
  # build_method: stacked   # stacked (unset: the default) | dissociated (S8.2); cycle N > 1 reads
                            #   cycle N-1's transfer/constraints.yaml, whose protocol.* keys (rule S1)
                            #   override this section, as its build_filter.* keys override build_filter

transfer:                   # thesis 7.4, S9 (stages/transfer.py); lab data layout: lab_data/README.md
  lab_dir: lab_data         # lab data root; cycle N is read from {lab_dir}/cycle{N}
  designs: [examples/designs]   # extra design folders/files searched for the ids in metadata.yaml
  from_build_filter: true   # also search results/cycle{N}/build_filter/selected (runs the cycle's filters first)
  runs: 10                  # noisy silico runs per orientation; paper 25 (S9.1)
  seconds: 20.0             # silico evaluation time (s); paper 60 (18750 steps)
  settle: null              # settle time (s); null = environment default (1 s = 312 steps)
  sigma: 0.4pi              # phase noise s.d. (rad), N(0, (0.4 pi)^2) (S9.1)
  seed: 0                   # noise seed of the silico runs
  smooth_sigma_s: 30.0      # Gaussian smoothing of lab tracks (s) (S9.1)
  invert_axis: x            # inverted = 180 deg about the transverse plane: about x (dorsal <-> ventral)
  record_hz: 2.0            # silico trajectory sampling for the Fig. 7.4 plot (Hz)
  threshold: 10.0           # autocrop threshold (/255) (S9.1)
  use_colour: true          # use the channel convention (green FITC passive, red TRITC cardiac) in label matching
  score_all_candidates: true  # also rank every other known design for each picture ("which one was built?")
  pose_grid:                # perspectives searched (S9.1), degrees; preset paper = rotation 0..30 as published
    elevation: [-40, 60]
    azimuth: [-120, -60]
    rotation: [0, 360]      # every in-plane rotation: pictures may be taken at any orientation
    step: 10
    mirror: false           # true: also match mirror images (microscopes that flip pictures)
  body_length_um: null      # organism diameter without a picture scale; null = build_filter.body_length_um
  environment: null         # null = the top-level environment
  overlays: true            # write overlays/{organism}/{picture}.png

upscale:                    # thesis S11, Fig. S18 (stages/upscale.py): the upscaling filter
  top: 0                    # the N best-ranked champions passing B1-B3 to upscale; 0 = off
  factors: [2]              # refinement factors K (same physical size, voxel L/K); K = 1 is the reference
  seconds: null             # evaluation time (s) at every K; null = environment default (10 s)

viewer:                     # xenoloop view (stages/view.py); replays for the web viewer
  which: champions          # champions (all) | selected | passing: whose replays to precompute
  rate_hz: 30.0             # trajectory sample rate (Hz)
  seconds: null             # evaluation time (s) of each replay; null = environment default (10 s)
  noisy: 0                  # extra noisy runs (S9.1 phase noise N(0, (0.4 pi)^2)); the transfer check uses 25
  sigma: 1.2566370614359172 # phase noise s.d. (rad) for the noisy runs
  seed: 1                   # noise seed of the noisy runs
