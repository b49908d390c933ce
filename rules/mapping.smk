# Semantic Gaussian construction: the observation store -> Semantic Gaussian checkpoint per scene,
# its 3DGS PLY export, and the held-out rendering-quality table and figure (docs/mapping.md).
# It reads the observation store only.


rule mapping:
    input:
        observations="results/{split}/{scene}/observations.h5",
    output:
        checkpoint="results/{split}/{scene}/{variant}/gaussians.pt",
        ply="results/{split}/{scene}/{variant}/gaussians.ply",
        quality=report("results/{split}/{scene}/{variant}/map_quality.csv", category="Mapping", subcategory="{split}"),
        figure=report("results/{split}/{scene}/{variant}/map_quality.png", category="Mapping", subcategory="{split}"),
        stats="results/{split}/{scene}/{variant}/map_stats.json",
    params:
        config_json=variant_json("mapping"),
    threads: 1  # per-scene job: two scenes side by side on 2 cores beat one scene on two threads
    resources:
        mem_mb=attempt_mem_mb(6000),
        runtime=120,
        gpu=gpu_count("mapping"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/mapping/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/mapping/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.mapping --observations {input.observations} "
        "--out-checkpoint {output.checkpoint} --out-ply {output.ply} --quality-csv {output.quality} "
        "--quality-png {output.figure} --stats-json {output.stats} --threads {threads} --no-progress "
        "--config-json {params.config_json:q} 2> {log}"
