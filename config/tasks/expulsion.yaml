# S10.3 object expulsion (docs/tasks.md): maximise the distance a 2x2x2 projectile, dropped from one
# voxel above the workspace, is thrown; phases co-evolved; surface area to volume as an extra
# objective (for limbs). The paper's throwers were 100 % muscle and failed the build filter (B3
# here); this config evolves without build constraints, as the paper did, so the filter judges them.
# Use: snakemake --cores 2 --configfile config/tasks/expulsion.yaml
workspace: results/tasks/expulsion
generator:
  task: expulsion
  runs: 2                   # paper 5
  generations: 6            # paper 1000 (Fig. S14: the run 2 champion at 1000 generations)
  population: 6             # paper 50
  lattice: [8, 8, 7]
  phase_mode: cppn          # S10.3: phase offsets co-evolved (the phase output of the CPPN, pass 1)
  build_constraints: []     # S10.3: the thesis's unconstrained search; the build filter rejects afterwards
  objectives: [{name: displacement, sense: max}, {name: age, sense: min}, {name: contractile, sense: min},
               {name: surface_to_volume, sense: max}]   # S10.3: "an additional objective"
  seconds: 2.0              # paper: not given (10 s, the locomotion's)
  settle: 1.0
  task_seconds: null        # the replay and the champions' re-simulation: the thesis's 10 s
robustness:
  copies: 2                 # paper 20
  seconds: 2.0              # the generator's time: each copy scored in the task's scene (S7.1, S10)
transfer:
  lab_dir: lab_data/tasks/expulsion   # no lab data for this task yet: the cycle ends at its protocols
