# Transferability filter (thesis 7.4, S9, Fig. 7.4, Fig. S8) and the
# constraints it feeds back to the next cycle (Fig. 7.1, S6).
#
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

_TR = config.get("transfer") or {}
TRANSFER_LAB = str(_TR.get("lab_dir", "lab_data"))
TRANSFER_DESIGN_PATHS = [str(p) for p in (_TR.get("designs") or [])]
# `--config transfer={from_build_filter: false}` arrives as the string "false"
TRANSFER_FROM_BUILD_FILTER = str(_TR.get("from_build_filter", True)).strip().lower() not in ("false", "0", "no", "off")
# what the command needs from the workflow config (Snakemake may override config/config.yaml)
TRANSFER_CONFIG_JSON = _json.dumps(
    {
        "environment": config.get("environment", "water"),
        "build_filter": config.get("build_filter") or {},
        "generator": config.get("generator") or {},
        "protocol": config.get("protocol") or {},
        "transfer": {k: v for k, v in _TR.items() if k not in ("lab_dir", "designs", "from_build_filter")},
    },
    separators=(",", ":"),
)


def transfer_lab_dir(cycle):
    return f"{TRANSFER_LAB}/cycle{cycle}"


def transfer_organisms(cycle):
    """Organism folders (with a metadata.yaml) of a lab cycle, sorted."""
    root = Path(transfer_lab_dir(cycle))
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if (p / "metadata.yaml").is_file() and not p.name.startswith((".", "_")))


def _organism_files(cycle, organism):
    folder = Path(transfer_lab_dir(cycle)) / organism
    files = [folder / "metadata.yaml"]
    for sub in ("images", "tracks"):
        if (folder / sub).is_dir():
            files += sorted(p for p in (folder / sub).iterdir() if p.is_file())
    return [str(f) for f in files]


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
    }


def transfer_targets(cycle=1):
    """Outputs of one cycle's transfer stage (for `rule all`, when wired)."""
    return [f"{WS}/cycle{cycle}/transfer/{n}" for n in ("structure.csv", "behaviour.csv", "stats.json", "constraints.yaml")]


rule transfer_structure:
    """S9.1 / Fig. S8: structural error of one organism's pictures."""
    input:
        lab=transfer_organism_files,
        designs=transfer_design_paths,
    output:
        f"{WS}/cycle{{cycle}}/transfer/organisms/{{organism}}/structure.json",
    log:
        "logs/transfer_structure/cycle{cycle}/{organism}.log",
    benchmark:
        "benchmarks/transfer_structure/cycle{cycle}/{organism}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        organism=r"[^/]+",
    params:
        lab=lambda wc: transfer_lab_dir(wc.cycle),
        out=lambda wc: f"{WS}/cycle{wc.cycle}/transfer",
        cfg=TRANSFER_CONFIG_JSON,
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    shell:
        "xenoloop transfer {params.lab} --designs {input.designs} --out {params.out}"
        " --step structure --organism {wildcards.organism} --config-json '{params.cfg}' 2> {log}"


rule transfer_silico:
    """S9.1: the design 2 x N times under phase noise, upright and inverted."""
    input:
        design=transfer_design_file,
    output:
        f"{WS}/cycle{{cycle}}/transfer/silico/{{design_id}}.json",
    log:
        "logs/transfer_silico/cycle{cycle}/{design_id}.log",
    benchmark:
        "benchmarks/transfer_silico/cycle{cycle}/{design_id}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        design_id=r"[^/]+",
    params:
        lab=lambda wc: transfer_lab_dir(wc.cycle),
        out=lambda wc: f"{WS}/cycle{wc.cycle}/transfer",
        cfg=TRANSFER_CONFIG_JSON,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=120,
    shell:
        "xenoloop transfer {params.lab} --designs {input.design} --out {params.out}"
        " --step silico --design-id {wildcards.design_id} --config-json '{params.cfg}' 2> {log}"


rule transfer:
    """S9 + Fig. 7.1 feedback: tables, statistics, plots, constraints.yaml."""
    input:
        unpack(transfer_gather_inputs),
    output:
        structure=f"{WS}/cycle{{cycle}}/transfer/structure.csv",
        behaviour=f"{WS}/cycle{{cycle}}/transfer/behaviour.csv",
        silico=f"{WS}/cycle{{cycle}}/transfer/silico.csv",
        stats=f"{WS}/cycle{{cycle}}/transfer/stats.json",
        constraints=f"{WS}/cycle{{cycle}}/transfer/constraints.yaml",
        next_cycle=f"{WS}/cycle{{cycle}}/transfer/next_cycle.yaml",
        report=f"{WS}/cycle{{cycle}}/transfer/report.md",
        errors=f"{WS}/cycle{{cycle}}/transfer/errors.json",
    log:
        "logs/transfer/cycle{cycle}.log",
    benchmark:
        "benchmarks/transfer/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        lab=lambda wc: transfer_lab_dir(wc.cycle),
        out=lambda wc: f"{WS}/cycle{wc.cycle}/transfer",
        cfg=TRANSFER_CONFIG_JSON,
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    shell:
        "xenoloop transfer {params.lab} --designs {input.designs} --out {params.out}"
        " --step gather --cycle {wildcards.cycle} --config-json '{params.cfg}' 2> {log}"
