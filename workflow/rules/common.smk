# Helpers shared by the stage modules (snakemake-workflow catalog style) -
# config validation, the workspace, and the targets of the default target.
import json
import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate



def _typed(node):
    """`snakemake --config generator={runs: 10}` hands nested values over as
    strings ('10'); turn numbers, booleans and null back into values so the
    schema checks what the user meant (and names the key if it is wrong)."""
    import yaml

    if isinstance(node, dict):
        return {k: _typed(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_typed(v) for v in node]
    if isinstance(node, str):
        try:
            value = yaml.safe_load(node)
        except Exception:
            return node
        if isinstance(value, (bool, int, float)) or (value is None and node.strip() in ("null", "~")):
            return value
        if isinstance(value, (dict, list)) and node.strip()[:1] in "{[":
            return _typed(value)
    return node


config.update(_typed(dict(config)))

# start-up check (pipeline/workflow_config.py): a typo names the key, the closest
# known key and what it means; `environment` must be land, water or an existing,
# valid file; both stop the workflow here, before any job (or any rerun) starts
sys.path.insert(0, str(Path(workflow.basedir)))
from pipeline.workflow_config import config_problems, format_problems

_config_problems = config_problems(config, Path(workflow.basedir) / "workflow/schemas/config.schema.yaml")
if _config_problems:
    print(format_problems(_config_problems), file=sys.stderr)
    raise SystemExit(1)
validate(config, schema="../schemas/config.schema.yaml")  # passes now; fills in the defaults

WS = config["workspace"]     # the schema filled in the defaults of the workflow-only keys
CYCLES = int(config["cycles"])


def _simulator_threads():
    """Threads of a simulating job: simulator.threads, or the cores this
    run has (--cores), at most the CPUs this process may use; 1 on numpy.
    Snakemake never gives a job more than --cores, so jobs x threads never
    exceeds the cores. Under a cluster executor (no --cores) 1, in the
    submitting process and inside the job alike."""
    from pipeline.sim.backend import available_cpus

    sim = config.get("simulator") or {}
    if sim.get("backend") == "numpy":
        return 1
    if sim.get("threads"):
        return int(sim["threads"])
    if workflow.remote_exec:
        # inside a cluster job (e.g. the SLURM job step): the job was
        # allocated what the submitting process computed below, 1
        return 1
    try:
        cores = int(workflow.cores or 1)
    except WorkflowError:
        # a cluster executor (--executor slurm) runs without --cores: each
        # job is its own allocation of its rule's threads; one unless
        # simulator.threads says more
        return 1
    return max(1, min(cores, available_cpus()))


SIM_THREADS = _simulator_threads()


def simulator_args(wildcards, threads):
    """' --threads N' for a simulating job: N = the threads the workflow
    allocated it (its rule's `threads:`); the backend reaches the stage in
    the settings document (stage_settings), as every setting does."""
    return f" --threads {threads}"

# rule modules in loop order (thesis Fig. 7.1)
STAGE_RULE_FILES = [
    "workflow/rules/simulate.smk",
    "workflow/rules/generator.smk",
    "workflow/rules/filters.smk",
    "workflow/rules/protocol.smk",
    "workflow/rules/transfer.smk",
    "workflow/rules/viewer.smk",
    "workflow/rules/upscale.smk",
    "workflow/rules/tasks.smk",
]

EXAMPLE_DESIGNS = sorted(p.name[: -len(".design.json")] for p in Path("examples/designs").glob("*.design.json"))


def output_ancestor(key, up=1):
    """A params function: the directory ``up`` levels above output ``key``
    (so no path prefix is hard-coded next to the output it belongs to)."""

    def get(wildcards, output):
        return str(Path(output[key]).parents[up - 1])

    return get


def previous_cycle_constraints(wildcards):
    """Cycle N > 1 reads the constraints cycle N-1's transfer stage fed back
    (Fig. 7.1): an input of the generator, build filter and protocol jobs."""
    cycle = int(wildcards.cycle)
    return [f"{WS}/cycle{cycle - 1}/transfer/constraints.yaml"] if cycle > 1 else []


def constraints_arg(wildcards, input):
    """' --constraints FILE' when the job has a constraints input, else ''."""
    return f" --constraints {input.constraints}" if input.constraints else ""


def stage_settings(*sections):
    """THE way settings reach a stage (docs/settings.md): one JSON document
    for its `--settings` -- the shared top-level `environment` and
    `simulator.backend` plus the
    config sections the stage reads, as the effective config has them
    (profiles and --config included). The stage layers it (pipeline/
    settings.py): defaults < --config < this document < the previous
    cycle's constraints < flags. A params value, so a changed setting
    reruns exactly the stages that read it."""
    doc = {"environment": setting("", "environment"),
           "simulator": {"backend": setting("simulator", "backend")}}
    for section in sections:
        doc[section] = dict(config.get(section) or {})
    return json.dumps(doc, sort_keys=True)


def setting(section, key):
    """A config value the workflow itself needs (a target, a resource
    estimate), or its one default (pipeline/sections.py) when left out."""
    from pipeline.sections import default

    values = config if not section else (config.get(section) or {})
    return values[key] if values.get(key) is not None else default(section, key)


def _lab_cycle_ready(cycle):
    """Lab data for ``cycle`` is in (at least one organism folder with a
    metadata.yaml under lab_data/cycle{N})."""
    lab = Path(str(setting("transfer", "lab_dir"))) / f"cycle{cycle}"
    return lab.is_dir() and any((p / "metadata.yaml").is_file() for p in lab.iterdir())


def cycle_outputs(cycle):
    """What one design-manufacture cycle produces before the lab (Fig. 7.1):
    champions, the robustness and build filter tables with Fig. S4, the
    protocols of the selected designs and the viewer's replays."""
    c = f"{WS}/cycle{cycle}"
    return [
        f"{c}/champions/champions.csv",
        f"{c}/robustness/robustness.csv",
        f"{c}/build_filter/build_filter.csv",
        f"{c}/protocols/protocols.done",
        f"{c}/viewer/trajectories",
    ]


def upscale_targets(cycle):
    """The upscaling filter's table when upscale.top > 0 (off by default)."""
    return [f"{WS}/cycle{cycle}/upscale/ranks.csv"] if int(setting("upscale", "top")) > 0 else []


def final_outputs():
    """Targets of the default target (all), for cycles 1..config['cycles']. A cycle whose lab
    data is in also runs the transferability filter and writes
    constraints.yaml (+ next_cycle.yaml); cycle N+1 needs cycle N's
    constraints, so the workflow stops cleanly at the first cycle still
    waiting for the lab and says so."""
    targets = []
    for cycle in range(1, CYCLES + 1):
        targets += cycle_outputs(cycle) + upscale_targets(cycle) + task_targets(cycle)
        if _lab_cycle_ready(cycle):
            targets += transfer_targets(cycle) + [f"{WS}/cycle{cycle}/transfer/next_cycle.yaml"]
        else:
            nxt = "" if cycle == CYCLES else f"; cycle {cycle + 1} (of {CYCLES}) waits for it"
            print(f"xenoloop: cycle {cycle} ends at its protocols ({WS}/cycle{cycle}/protocols/): "
                  f"waiting for lab data in lab_data/cycle{cycle}/ (layout: lab_data/README.md){nxt}",
                  file=sys.stderr)
            break
    return targets


def print_cycle_summary():
    """When the workflow finishes: per cycle, the champions, how many pass
    B1-B3, the selected design and its protocol, or why nothing was
    selected (pipeline/cycle_summary.py; also `xenoloop summary`)."""
    try:
        from pipeline.cycle_summary import summarize
    except ImportError as exc:  # the package is not importable from Snakemake's interpreter
        print(f"xenoloop: no summary ({exc}); run `xenoloop summary {WS}`", file=sys.stderr)
        return
    print(summarize(WS, CYCLES), file=sys.stderr)


# ---- helpers of workflow/rules/generator.smk ----
# Generator (thesis S4, S5.1): independent AFPO runs as separate jobs over a
# `seed` wildcard (1..generator.runs), then one job that gathers the run
# champions for the robustness filter (workflow/rules/filters.smk):
#   results/cycle{N}/generator/run{seed}/{champion.design.json,history.csv,fitness.png,checkpoint/}
#   results/cycle{N}/champions/{champions.csv,designs/c{N}-r{seed:03d}.design.json}
# Runs checkpoint into run{seed}/checkpoint/ (not a declared output, so a killed
# or re-triggered job resumes there instead of starting again). Cycle N > 1
# reads the constraints the transfer stage wrote in cycle N-1.


def _generator_warm(wildcards):
    """Cycle N > 1 with generator.warm_start: cycle N-1's champions open
    each run's first population."""
    cycle = int(wildcards.cycle)
    if cycle > 1 and _truthy(setting("generator", "warm_start")):
        return [f"{WS}/cycle{cycle - 1}/champions/designs"]
    return []


def _generator_warm_arg(wildcards, input):
    return f" --warm-start {input.warm}" if input.warm else ""


def _truthy(value):
    """`--config generator={warm_start: true}` may hand the value over as a string."""
    return str(value).strip().lower() in ("true", "1", "yes", "on")


def _generator_runs():
    return list(range(1, int(setting("generator", "runs")) + 1))


def _generator_run_dir(wildcards):
    return f"{WS}/cycle{wildcards.cycle}/generator/run{wildcards.seed}"


def _generator_runtime(wildcards):
    """Minutes: generations x (population + 1) x ~450 voxels x steps at
    1e6 voxel-steps/s, doubled. bench/bench_generator.py measured 0.65e6 on
    one core (paper generation: 108.7 s, i.e. 30 h per 1000 generations), so
    the margin is ~1.5x; a job killed at its time limit resumes from its
    checkpoint when restarted."""
    g = lambda key: float(setting("generator", key))
    steps = (g("seconds") + g("settle")) / 0.0032
    sec = (g("generations") + 1) * (g("population") + 1) * 450 * steps / 1e6
    return max(10, int(2 * sec / 60))


def _generator_champions(wildcards):
    return expand(
        f"{WS}/cycle{wildcards.cycle}/generator/run{{seed}}/champion.design.json",
        seed=_generator_runs(),
    )


# ---- helpers of workflow/rules/filters.smk ----
# Robustness filter (S7.1) and build filter (S7.2, Fig. S4), per cycle:
#   champions/designs/*.design.json -> robustness/robustness.csv
#   -> build_filter/build_filter.csv + fig_s4.{png,md} + selected/*.design.json
# Thin shells around `xenoloop robustness` and `xenoloop build-filter`.
# The champions directory is the generator's output (workflow/rules/generator.smk).
# Cycle N > 1's build filter also reads cycle N-1's constraints.yaml
# (build_filter.* keys); the settings document goes in as --settings, below
# the constraints (docs/settings.md).


def selected_designs(wildcards):
    """The designs the build filter selected for cycle {cycle}, sorted (for
    per-design fan-out downstream, e.g. the realizability stage)."""
    sel = checkpoints.build_filter.get(cycle=wildcards.cycle).output.selected
    names = sorted(glob_wildcards(f"{sel}/{{name}}.design.json").name)
    return [f"{sel}/{n}.design.json" for n in names]


# ---- helpers of workflow/rules/protocol.smk ----
# Realizability generator (thesis 7.4, S8, Fig. S6, Tables S1-S3): one lab
# protocol (PDF + CSVs + lab-data templates) per design the build filter
# selected. Thin shell around `xenoloop protocol`; lab constants live in
# protocols/ (config: protocol.constants). Cycle N > 1 also reads cycle N-1's
# constraints.yaml (protocol.* keys, e.g. build_method = dissociated).


def _protocol_out(wildcards, output):
    """The protocol directory (parent of protocol.pdf)."""
    return str(Path(output.pdf).parent)


def protocol_targets(wildcards):
    """protocol.pdf of every design selected by the build filter for
    cycle {cycle} (data-dependent: waits for the build_filter checkpoint)."""
    sel = checkpoints.build_filter.get(cycle=wildcards.cycle).output.selected
    names = sorted(glob_wildcards(f"{sel}/{{design}}.design.json").design)
    return [f"{WS}/cycle{wildcards.cycle}/protocols/{n}/protocol.pdf" for n in names]


# ---- helpers of workflow/rules/transfer.smk ----
# Transferability filter (thesis 7.4, S9, Fig. 7.4, Fig. S8) and the
# constraints it feeds back to the next cycle (Fig. 7.1, S6).
#
#   lab_data/cycle{N}/{organism}/videos/{video}.mp4|avi|mov (listed under videos:)
#     -> lab_data/cycle{N}/{organism}/tracks/{video}.tracked.{csv,png} (one job per video)
#   lab_data/cycle{N}/{organism}/{metadata.yaml,images/*,tracks/*}
#     -> transfer/organisms/{organism}/structure.json   (one job per organism)
#   design {id}
#     -> transfer/silico/{id}.json                       (one job per design)
#   all of them -> transfer/{structure.csv,behaviour.csv,silico.csv,stats.json,
#                            constraints.yaml,next_cycle.yaml,report.md,errors.json}
#
# Dropping new pictures into one organism's folder and rerunning snakemake
# rescores only that organism (its input files changed) and the gather rule.
import json as _json

import yaml as _yaml

from pipeline.labdata.loader import video_entries
from pipeline.protocol.imaging_plan import VIDEO_OVERLAY_SUFFIX, VIDEO_TRACK_SUFFIX

TRANSFER_LAB = str(setting("transfer", "lab_dir"))
TRANSFER_DESIGN_PATHS = [str(p) for p in setting("transfer", "designs")]
# `--config transfer={from_build_filter: false}` arrives as the string "false"
TRANSFER_FROM_BUILD_FILTER = _truthy(setting("transfer", "from_build_filter"))
# the transfer stage reads its section, and the generator's, build filter's and
# protocol's (its feedback rules compare their values; next_cycle.yaml previews them)
TRANSFER_SETTINGS = stage_settings("transfer", "generator", "build_filter", "protocol")


def transfer_lab_dir(cycle):
    return f"{TRANSFER_LAB}/cycle{cycle}"


def transfer_organisms(cycle):
    """Organism folders (with a metadata.yaml) of a lab cycle, sorted."""
    root = Path(transfer_lab_dir(cycle))
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if (p / "metadata.yaml").is_file() and not p.name.startswith((".", "_")))


def _is_tracker_output(path):
    return path.name.endswith((VIDEO_TRACK_SUFFIX, VIDEO_OVERLAY_SUFFIX))


def _organism_files(cycle, organism):
    """An organism's lab files: metadata, pictures, tracks, and the tracks
    the track_video rule makes from its listed videos (a listed video that
    is not there yet is left to the loader to report)."""
    folder = Path(transfer_lab_dir(cycle)) / organism
    files = [folder / "metadata.yaml"]
    for sub in ("images", "tracks"):
        if (folder / sub).is_dir():
            files += sorted(p for p in (folder / sub).iterdir() if p.is_file() and not _is_tracker_output(p))
    files += [e["track"] for e in video_entries(folder) if Path(e["video"]).is_file()]
    return [str(f) for f in files]


def _video_entry(wildcards):
    folder = Path(transfer_lab_dir(wildcards.cycle)) / wildcards.organism
    for e in video_entries(folder):
        if Path(e["video"]).stem == wildcards.video:
            return e
    raise ValueError(f"track_video: no video {wildcards.video}.* listed under videos: in {folder}/metadata.yaml")


def track_video_file(wildcards):
    """The video listed in metadata.yaml whose tracks are asked for (S9.1)."""
    return _video_entry(wildcards)["video"]


def track_video_args(wildcards):
    """' --fps F --roi x,y,w,h' from the video's metadata.yaml entry (params,
    so a changed entry re-tracks only that video)."""
    e = _video_entry(wildcards)
    return (f" --fps {e['fps']}" if e["fps"] else "") + (f" --roi {e['roi']}" if e["roi"] else "")


def transfer_organism_files(wildcards):
    return _organism_files(wildcards.cycle, wildcards.organism)


def transfer_all_lab_files(wildcards):
    out = []
    for o in transfer_organisms(wildcards.cycle):
        out += _organism_files(wildcards.cycle, o)
    review = Path(transfer_lab_dir(wildcards.cycle)) / "constraints.review.yaml"
    if review.is_file():
        out.append(str(review))
    return out


def transfer_design_paths(wildcards):
    """Folders/files searched for the designs named in metadata.yaml."""
    paths = [p for p in TRANSFER_DESIGN_PATHS if Path(p).exists()]
    if TRANSFER_FROM_BUILD_FILTER:
        paths.append(f"{WS}/cycle{wildcards.cycle}/build_filter/selected")
    return paths


def transfer_design_ids(cycle):
    """Design ids named by the organisms' metadata files (sorted)."""
    ids = set()
    for o in transfer_organisms(cycle):
        try:
            meta = _yaml.safe_load((Path(transfer_lab_dir(cycle)) / o / "metadata.yaml").read_text())
        except Exception:
            continue  # a broken metadata.yaml is reported by the gather step
        if isinstance(meta, dict) and meta.get("design_id"):
            ids.add(str(meta["design_id"]))
    return sorted(ids)


def _design_file_in(paths, design_id):
    for p in paths:
        p = Path(p)
        files = sorted(p.rglob("*.design.json")) if p.is_dir() else [p]
        for f in files:
            try:
                if _json.loads(f.read_text()).get("id") == design_id:
                    return str(f)
            except Exception:
                continue
    return None


def transfer_design_file(wildcards):
    """The design file of {design_id}: the configured folders first, then
    the build filter's selection (after its checkpoint ran)."""
    f = _design_file_in([p for p in TRANSFER_DESIGN_PATHS if Path(p).exists()], wildcards.design_id)
    if f is None and TRANSFER_FROM_BUILD_FILTER:
        sel = checkpoints.build_filter.get(cycle=wildcards.cycle).output.selected
        f = _design_file_in([sel], wildcards.design_id)
    if f is None:
        raise ValueError(
            f"transfer: design {wildcards.design_id!r} named in {transfer_lab_dir(wildcards.cycle)} "
            f"is in none of {TRANSFER_DESIGN_PATHS} nor the build filter's selection"
        )
    return f


def transfer_gather_inputs(wildcards):
    c = wildcards.cycle
    return {
        "structure": expand(f"{WS}/cycle{c}/transfer/organisms/{{organism}}/structure.json", organism=transfer_organisms(c)),
        "silico": expand(f"{WS}/cycle{c}/transfer/silico/{{design_id}}.json", design_id=transfer_design_ids(c)),
        "lab": transfer_all_lab_files(wildcards),
        "designs": transfer_design_paths(wildcards),
        # the cycle's build filter verdicts: evidence for the next cycle's generator constraints
        # (feedback rule F1); a transfer stage run on its own, with from_build_filter
        # false, goes without
        "build_filter": [f"{WS}/cycle{c}/build_filter/build_filter.csv"] if TRANSFER_FROM_BUILD_FILTER else [],
    }


def transfer_build_filter_arg(wildcards, input):
    """' --build-filter CSV' when the gather job has the build filter's table."""
    return f" --build-filter {input.build_filter}" if input.build_filter else ""


def transfer_targets(cycle=1):
    """Outputs of one cycle's transfer stage (for `rule all`, when wired)."""
    return [f"{WS}/cycle{cycle}/transfer/{n}" for n in ("structure.csv", "behaviour.csv", "stats.json", "constraints.yaml")]


# ---- helpers of workflow/rules/viewer.smk ----
# Viewer data (docs/architecture.md "Look and feel"): replays of a cycle's candidates
# for `xenoloop view` (upright + inverted, S9.1; optional noisy runs).
#
# Prepare and open:
#   snakemake --cores 2 results/cycle1/viewer/trajectories
#   xenoloop view results            # prints http://127.0.0.1:8080/ ; Ctrl-C stops it
# The viewer also works without this rule (replays can be simulated on demand
# from the page); it only picks the files up from results/cycle{N}/viewer/.
# Serving is interactive, so it is not a rule.


# ---- helpers of workflow/rules/tasks.smk ----
# The S10 applications (docs/tasks.md): the task replay of each cycle's champions.

TASK = setting("generator", "task")


def task_targets(cycle):
    """The task replay's table, when generator.task is an S10 application."""
    return [] if TASK == "locomotion" else [f"{WS}/cycle{cycle}/task/{TASK}.csv"]


def _task_histories(wildcards):
    return expand(f"{WS}/cycle{wildcards.cycle}/generator/run{{seed}}/history.csv", seed=_generator_runs())
