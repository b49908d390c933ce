# Semantic Gaussian construction: the observation store -> Semantic Gaussian checkpoint per scene,
# its 3DGS PLY export, and the held-out rendering-quality table and figure (docs/mapping.md).


rule fit_semantic_gaussians:
    input:
        observations="results/{split}/{scene}/observations.h5",
        scene_json=f"{SCENES}/{{split}}/{{scene}}/{{scene}}.scene.json",
    output:
        checkpoint="results/{split}/{scene}/{variant}/gaussians.pt",
        ply="results/{split}/{scene}/{variant}/gaussians.ply",
        quality=report("results/{split}/{scene}/{variant}/map_quality.csv", category="Mapping", subcategory="{split}"),
        figure=report("results/{split}/{scene}/{variant}/map_quality.png", category="Mapping", subcategory="{split}"),
        stats="results/{split}/{scene}/{variant}/map_stats.json",
    params:
        config_json=lambda wildcards: stage_json("map", wildcards.variant),
    threads: 2
    resources:
        mem_mb=6000,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/map/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/map/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.mapping --observations {input.observations} --scene-json {input.scene_json} "
        "--out-checkpoint {output.checkpoint} --out-ply {output.ply} --quality-csv {output.quality} "
        "--quality-png {output.figure} --stats-json {output.stats} --threads {threads} --no-progress "
        "--config-json {params.config_json:q} 2> {log}"
