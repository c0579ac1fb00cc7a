$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  xenoloop workflow configuration (config/config.yaml; profiles in
  config/profiles/). Every number the thesis fixes is a named value with the
  paper's value noted. Validated at start-up by snakemake.utils.validate, so a
  typo or out-of-range value stops the workflow naming the key. Every
  default here equals the one in the dataclass of the section's library
  module (pipeline/sections.py; tests/test_settings.py checks it).
type: object
additionalProperties: false
definitions:
  angle:
    description: radians, as a number or an expression such as 0.4pi, -pi/2
    oneOf:
      - type: number
      - type: string
        pattern: "^\\s*-?\\s*([0-9.]+\\s*\\*?\\s*)?pi(\\s*/\\s*[0-9.]+)?\\s*$"
  seconds_or_null:
    oneOf: [{type: "null"}, {type: number, minimum: 0}]
properties:
  workspace: {type: string, default: results, description: "root of results/cycle{N}/..."}
  cycles: {type: integer, minimum: 1, default: 1, description: "design-manufacture cycles to run (Fig. 7.1)"}
  environment:
    type: string
    default: water
    description: "simulation environment: land (pass 1), water (pass 2, S6) or an environment file"
  simulator:
    type: object
    additionalProperties: false
    default: {}
    description: "the simulator every simulating stage uses (docs/simulator.md)"
    properties:
      backend: {type: string, enum: [auto, numba, numpy], default: auto,
                description: "auto: numba when installed, else numpy (one warning); results agree to 1e-9"}
      threads: {oneOf: [{type: "null"}, {type: integer, minimum: 1}], default: null,
                description: "threads per simulating job; null = Snakemake's --cores, at most the CPUs available"}
  generator:
    type: object
    additionalProperties: false
    description: "generator stage, thesis S4 (CPPN) and S5 (AFPO)"
    properties:
      runs: {type: integer, minimum: 1, default: 100, description: "independent runs r = 1..runs, seed base_seed + r (S5.1: 100)"}
      base_seed: {type: integer, minimum: 0, default: 0, description: "run r of cycle 1 uses seed base_seed + r (paper 0: seed = run number, S5.1); later cycles draw theirs from (base_seed + r, cycle)"}
      build_constraints:
        type: array
        items: {enum: [B1, B2, B3]}
        uniqueItems: true
        default: []
        description: "build filter conditionals (S7.2) evolution must respect, judged by the build filter's rules and the build_filter section's thresholds; [] = the thesis's unconstrained search (paper profile)"
      build_mode: {enum: [validity, objective], default: validity, description: "validity: a child failing a build constraint is re-mutated (as for min_fill) | objective: the number failed is one more AFPO objective (min)"}
      algorithm: {enum: [afpo, pgpe, pgpe-restart], default: afpo, description: "afpo: AFPO over CPPN genomes (S5.1) | pgpe: PGPE + Adam on the ternary cells under a fixed random actuation pattern (S5.5, Fig. S16) | pgpe-restart: the same, restarted every 1000 evaluations (SGDre)"}
      warm_start: {type: boolean, default: false, description: "cycle N > 1: each run's first population starts from cycle N-1's champions (re-mutated until valid under the new constraints)"}
      generations: {type: integer, minimum: 0, default: 1000, description: "AFPO generations (S5.1: 1000)"}
      population: {type: integer, minimum: 2, default: 50, description: "population size (S5.1: 50)"}
      n_random: {type: integer, minimum: 0, default: 1, description: "random individuals injected per generation (S5.1)"}
      checkpoint_every: {type: integer, minimum: 1, default: 10, description: "generations between checkpoints"}
      lattice:
        type: array
        items: {type: integer, minimum: 1}
        minItems: 3
        maxItems: 3
        default: [8, 8, 7]
        description: "workspace (S2)"
      phase_mode: {enum: [random, cppn], default: random, description: "random per-cell offsets per clade (pass 2, S6) or a second CPPN (pass 1)"}
      phase_range:
        type: array
        minItems: 2
        maxItems: 2
        items: {$ref: "#/definitions/angle"}
        description: "phase offset range (rad), U(-pi/2, pi/2) in the thesis"
      objectives:
        type: array
        minItems: 1
        default: [{name: displacement, sense: max}, {name: age, sense: min}, {name: contractile, sense: min}]
        description: "AFPO objectives and directions (S5.1)"
        items:
          type: object
          additionalProperties: false
          required: [name, sense]
          properties:
            name: {type: string}
            sense: {enum: [max, min]}
      min_fill: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "validity: share of lattice cells filled (pass 2: 0.5, pass 1: 0.25)"}
      min_contractile: {type: integer, minimum: 0, default: 1, description: "validity: contractile voxels required"}
      seconds: {type: number, exclusiveMinimum: 0, default: 10.0, description: "evaluation time (s), S5.2: 10"}
      settle: {type: number, minimum: 0, default: 1.0, description: "settle time under gravity (s), paper 1"}
      max_neutral_tries: {type: integer, minimum: 1, default: 1500, description: "neutral mutation retries (S4.1)"}
      mutation_mode: {enum: [accumulate, restart], default: accumulate, description: "neutral retries accumulate (thesis) or restart (published code)"}
      cppn_style: {enum: [thesis, code], default: thesis, description: "CPPN input/output convention: thesis text or published code"}
      retry_invalid: {type: boolean, default: true, description: "retry mutations that give invalid designs"}
      ranking: {enum: [fronts, count], default: fronts, description: "Pareto fronts (thesis) or dominator count (published code)"}
      tie_break: {enum: [none, newer], default: none, description: "exact ties: none (thesis) or the older loses (code)"}
      task: {enum: [locomotion, manipulation, transport, expulsion, aggregation], default: locomotion,
             description: "goal behaviour (docs/tasks.md): locomotion (S5.2) or an S10 application; config/tasks/{task}.yaml"}
      task_seconds: {oneOf: [{type: "null"}, {type: number, exclusiveMinimum: 0}], default: null,
                     description: "evaluation time (s) of the task replay and of the champions' re-simulation in their task's scene; null = the thesis's for the task (S10.1: 30, else 10)"}
  robustness:
    type: object
    additionalProperties: false
    description: "robustness filter, thesis S7.1"
    properties:
      copies: {type: integer, minimum: 1, default: 20, description: "noisy copies per design (S7.1: 20)"}
      first_seed: {type: integer, minimum: 0, default: 1, description: "copy k uses seed first_seed + k - 1"}
      sigma: {$ref: "#/definitions/angle", default: 0.4pi, description: "phase noise s.d. (rad), 0.4 pi"}
      seed_mode: {enum: [common, design], default: common, description: "same seeds for every design (paper) or mixed with the design id"}
      clip: {type: boolean, default: true, description: "clip noisy phases to [phase_min, phase_max]"}
      phase_min: {$ref: "#/definitions/angle", default: -pi/2}
      phase_max: {$ref: "#/definitions/angle", default: pi/2}
      seconds: {oneOf: [{type: "null"}, {type: number, exclusiveMinimum: 0}], default: null, description: "evaluation time of every copy (s); null = the environment's (10 s, S5.2), for a scene task (generator.task) the thesis's time for it (S10.1: 30 s)"}
      settle: {$ref: "#/definitions/seconds_or_null", default: null, description: "settle time (s); null = environment default"}
  build_filter:
    type: object
    additionalProperties: false
    description: "build filter, thesis S7.2 / Fig. S4"
    properties:
      min_gap_um: {type: number, exclusiveMinimum: 0, default: 100.0, description: "B2: smallest stable concavity (um)"}
      body_length_um: {type: number, exclusiveMinimum: 0, default: 850.0, description: "B2: body length over the longest axis (um)"}
      min_gap_voxels: {oneOf: [{type: "null"}, {type: integer, minimum: 1}], default: null, description: "B2: fixed minimal gap (voxels); null = derived"}
      gap_rule: {enum: [box, axis], default: box, description: "B2 rule"}
      enclosed_cavities: {type: boolean, default: true, description: "B2: enclosed cavities fail"}
      passive_threshold: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.5, description: "B3: passive share must be strictly above"}
      select: {type: integer, minimum: 0, default: 1, description: "designs selected for build"}
      fallback: {enum: [none, top], default: none, description: "none: the paper's rule; top: if none pass, pass on the best-ranked one, stamped not buildable"}
  protocol:
    type: object
    additionalProperties: false
    description: "realizability generator, thesis 7.4 / S8"
    properties:
      constants: {type: ["string", "null"], default: null, description: "lab constants folder or YAML; null = the shipped protocols/"}
      body_length_um: {oneOf: [{type: "null"}, {type: number, exclusiveMinimum: 0}], default: null}
      upsample: {oneOf: [{type: "null"}, {type: integer, minimum: 1}], default: null}
      organisms: {oneOf: [{type: "null"}, {type: integer, minimum: 1}], default: null}
      force: {type: boolean, default: false, description: "print stamped protocols for unbuildable designs"}
      build_method: {enum: [stacked, dissociated], description: "layering plan to follow (S8.2); unset = stacked; the previous cycle's constraint (rule S1) overrides it"}
  transfer:
    type: object
    additionalProperties: false
    description: "transferability filter, thesis S9"
    properties:
      lab_dir: {type: string, default: lab_data}
      designs: {type: array, items: {type: string}, default: [], description: "extra design folders/files searched for the ids in metadata.yaml"}
      from_build_filter: {type: boolean, default: true, description: "also search the build filter's selected designs"}
      runs: {type: integer, minimum: 0, default: 25, description: "noisy silico runs per orientation (S9.1: 25; 0 = none)"}
      seconds: {type: number, exclusiveMinimum: 0, default: 60.0, description: "silico evaluation time (s), S9.1: 60"}
      settle: {$ref: "#/definitions/seconds_or_null", default: null}
      sigma: {$ref: "#/definitions/angle", default: 0.4pi}
      seed: {type: integer, minimum: 0, default: 0}
      smooth_sigma_s: {type: number, exclusiveMinimum: 0, default: 30.0, description: "Gaussian smoothing of tracks (s)"}
      invert_axis: {enum: [x, y], default: x}
      record_hz: {type: number, exclusiveMinimum: 0, default: 2.0}
      threshold: {type: number, minimum: 0, maximum: 255, default: 10.0, description: "autocrop threshold (/255)"}
      use_colour: {type: boolean, default: true}
      score_all_candidates: {type: boolean, default: true}
      pose_grid:
        description: "perspectives searched (S9.1): a preset name, or a mapping (keys override the preset)"
        oneOf:
          - enum: [all-rotations, paper]
          - type: object
            additionalProperties: false
            properties:
              preset: {enum: [all-rotations, paper], default: all-rotations, description: "all-rotations: every in-plane rotation; paper: rotation 0..30 deg as published"}
              elevation: {type: array, items: {type: number}, minItems: 2, maxItems: 2, description: "degrees [low, high] (paper -40..60)"}
              azimuth: {type: array, items: {type: number}, minItems: 2, maxItems: 2, description: "degrees [low, high] (paper -120..-60)"}
              rotation: {type: array, items: {type: number}, minItems: 2, maxItems: 2, description: "in-plane rotation [low, high]; a span of 360 is the whole turn (paper 0..30)"}
              step: {type: number, exclusiveMinimum: 0, description: "grid step in degrees (paper 10)"}
              mirror: {type: boolean, default: false, description: "also match mirror images (microscopes that flip pictures)"}
      body_length_um: {oneOf: [{type: "null"}, {type: number, exclusiveMinimum: 0}], default: null}
      environment: {type: ["string", "null"], default: null}
      overlays: {type: boolean, default: true}
  upscale:
    type: object
    additionalProperties: false
    default: {}
    description: "the upscaling filter (S11, Fig. S18): best-ranked buildable champions on finer lattices, rank preservation"
    properties:
      top: {type: integer, minimum: 0, default: 0, description: "champions passing B1-B3 to upscale, best ranked first; 0 = off"}
      factors:
        type: array
        items: {type: integer, minimum: 2}
        minItems: 1
        default: [2, 3]
        description: "refinement factors K (voxel edge L/K, same physical size)"
      seconds: {$ref: "#/definitions/seconds_or_null", default: null, description: "evaluation time (s) at every K; null = environment default"}
  viewer:
    type: object
    additionalProperties: false
    description: "viewer replays (stages/view.py)"
    properties:
      which: {enum: [champions, selected, passing], default: champions}
      rate_hz: {type: number, exclusiveMinimum: 0, default: 30.0}
      seconds: {$ref: "#/definitions/seconds_or_null", default: null}
      noisy: {type: integer, minimum: 0, default: 0}
      sigma: {type: number, minimum: 0, default: 1.2566370614359172}
      seed: {type: integer, minimum: 0, default: 1}
