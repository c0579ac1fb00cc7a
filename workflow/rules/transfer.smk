rule track_video:
    """S9.1: x-y track of one listed video (replaces the commercial tracker);
    written next to the organism's other tracks, so a new video re-tracks
    and rescores only its organism."""
    input:
        video=track_video_file,
    output:
        track=f"{TRANSFER_LAB}/cycle{{cycle}}/{{organism}}/tracks/{{video}}{VIDEO_TRACK_SUFFIX}",
        overlay=f"{TRANSFER_LAB}/cycle{{cycle}}/{{organism}}/tracks/{{video}}{VIDEO_OVERLAY_SUFFIX}",
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/track_video/cycle{cycle}/{organism}/{video}.log",
    benchmark:
        "benchmarks/track_video/cycle{cycle}/{organism}/{video}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        organism=r"[^/]+",
        video=r"[^/]+",
    params:
        opts=track_video_args,
        out=output_ancestor("track"),
    threads: 1
    resources:
        mem_mb=1500,
        runtime=60,
    shell:
        "xenoloop track {input.video} --out {params.out} --record-errors{params.opts} 2> {log}"


rule transfer_structure:
    """S9.1 / Fig. S8: structural error of one organism's pictures."""
    input:
        lab=transfer_organism_files,
        designs=transfer_design_paths,
    output:
        structure=f"{WS}/cycle{{cycle}}/transfer/organisms/{{organism}}/structure.json",
        overlays=report(
            directory(f"{WS}/cycle{{cycle}}/transfer/overlays/{{organism}}"),
            patterns=["{picture}.png"],
            caption="../report/overlays.rst",
            category="5. Transfer",
            subcategory="cycle {cycle}",
        ),
    conda:
        "../envs/xenoloop.yaml"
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
        settings=TRANSFER_SETTINGS,
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    shell:
        "mkdir -p {output.overlays} && xenoloop transfer {params.lab} --designs {input.designs} --out {params.out}"
        " --step structure --organism {wildcards.organism} --settings {params.settings:q} 2> {log}"


rule transfer_silico:
    """S9.1: the design 2 x N times under phase noise, upright and inverted."""
    input:
        design=transfer_design_file,
    output:
        f"{WS}/cycle{{cycle}}/transfer/silico/{{design_id}}.json",
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/transfer_silico/cycle{cycle}/{design_id}.log",
    benchmark:
        "benchmarks/transfer_silico/cycle{cycle}/{design_id}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
        design_id=r"[^/]+",
    params:
        sim=simulator_args,
        lab=lambda wc: transfer_lab_dir(wc.cycle),
        out=lambda wc: f"{WS}/cycle{wc.cycle}/transfer",
        settings=TRANSFER_SETTINGS,
    threads: SIM_THREADS
    resources:
        mem_mb=2000,
        runtime=120,
    shell:
        "xenoloop transfer {params.lab} --designs {input.design} --out {params.out}"
        " --step silico --design-id {wildcards.design_id} --settings {params.settings:q}{params.sim} 2> {log}"


rule transfer:
    """S9 + Fig. 7.1 feedback: tables, statistics, plots, constraints.yaml."""
    input:
        unpack(transfer_gather_inputs),
    output:
        structure=report(
            f"{WS}/cycle{{cycle}}/transfer/structure.csv",
            caption="../report/transfer.rst",
            category="5. Transfer",
            subcategory="cycle {cycle}",
        ),
        behaviour=report(
            f"{WS}/cycle{{cycle}}/transfer/behaviour.csv",
            caption="../report/transfer_behaviour.rst",
            category="5. Transfer",
            subcategory="cycle {cycle}",
        ),
        silico=f"{WS}/cycle{{cycle}}/transfer/silico.csv",
        stats=report(
            f"{WS}/cycle{{cycle}}/transfer/stats.json",
            caption="../report/transfer.rst",
            category="5. Transfer",
            subcategory="cycle {cycle}",
        ),
        constraints=report(
            f"{WS}/cycle{{cycle}}/transfer/constraints.yaml",
            caption="../report/transfer.rst",
            category="5. Transfer",
            subcategory="cycle {cycle}",
        ),
        next_cycle=f"{WS}/cycle{{cycle}}/transfer/next_cycle.yaml",
        report=report(
            f"{WS}/cycle{{cycle}}/transfer/report.md",
            caption="../report/transfer_report.rst",
            category="5. Transfer",
            subcategory="cycle {cycle}",
        ),
        errors=f"{WS}/cycle{{cycle}}/transfer/errors.json",
        plots=report(
            directory(f"{WS}/cycle{{cycle}}/transfer/plots"),
            patterns=["{plot}.png"],
            caption="../report/fig74.rst",
            category="5. Transfer",
            subcategory="cycle {cycle}",
        ),
    conda:
        "../envs/xenoloop.yaml"
    log:
        "logs/transfer/cycle{cycle}.log",
    benchmark:
        "benchmarks/transfer/cycle{cycle}.tsv"
    wildcard_constraints:
        cycle=r"\d+",
    params:
        lab=lambda wc: transfer_lab_dir(wc.cycle),
        out=lambda wc: f"{WS}/cycle{wc.cycle}/transfer",
        settings=TRANSFER_SETTINGS,
        build_filter=transfer_build_filter_arg,
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    shell:
        "mkdir -p {output.plots} && xenoloop transfer {params.lab} --designs {input.designs} --out {params.out}"
        " --step gather --cycle {wildcards.cycle}{params.build_filter} --settings {params.settings:q} 2> {log}"
