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
  copies: 20
  sigma: 1.2566370614359172 # 0.4 pi rad
  seconds: 10.0

build_filter:               # thesis S7.2 (stages/build_filter.py)
  min_gap_um: 100.0
  body_length_um: 850.0
  passive_threshold: 0.5
  select: 1

protocol: {}                # thesis 7.4, S8 (stages/protocol.py); lab constants in protocols/

transfer:                   # thesis S9 (stages/transfer.py)
  runs: 25
  seconds: 60.0
  sigma: 1.2566370614359172
  smooth_sigma_s: 30.0
