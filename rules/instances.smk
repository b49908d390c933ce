# Object instances from the Semantic Gaussians: DBSCAN clusters per goal label, their ranked
# training views, a top-down figure and (evaluation only) the match to the semantic sensor's objects:
# per category (instances_eval.csv) and per instance (instances_truth.csv, read by oracle ablations).


rule instances:
    input:
        checkpoint=lambda wildcards: stage_path("mapping", wildcards.split, wildcards.scene, wildcards.variant, "gaussians.pt"),
        observations="results/{split}/{scene}/observations.h5",
    output:
        instances="results/{split}/{scene}/{variant}/instances.h5",
        evaluation=report("results/{split}/{scene}/{variant}/instances_eval.csv", category="Instances", subcategory="{split}"),
        truth="results/{split}/{scene}/{variant}/instances_truth.csv",
        figure=report("results/{split}/{scene}/{variant}/instances.png", category="Instances", subcategory="{split}"),
    params:
        config_json=variant_json("instances"),
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=30,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/instances/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/instances/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.instances --checkpoint {input.checkpoint} --observations {input.observations} "
        "--out {output.instances} --evaluation-csv {output.evaluation} --truth-csv {output.truth} --figure {output.figure} "
        "--config-json {params.config_json:q} 2> {log}"
