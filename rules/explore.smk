# Frontier exploration in the first episode of each scene -> the observation store; and, for
# evaluation only, the ground-truth coverage of what it saw.


rule explore:
    input:
        unpack(get_explore_inputs),
    output:
        observations="results/{split}/{scene}/observations.h5",
        map=report("results/{split}/{scene}/exploration_map.png", category="Exploration", subcategory="{split}"),
        stats="results/{split}/{scene}/exploration_stats.json",
    params:
        config_json=job_json("explore"),
        scene_dir=explore_scene_dir,
    resources:
        mem_mb=attempt_mem_mb(4000),
        runtime=120,
        gpu=gpu_count("explore"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/explore/{split}/{scene}.log",
    benchmark:
        "benchmarks/explore/{split}/{scene}.tsv"
    shell:
        "python -m steps.explore --episodes {input.content} --split {wildcards.split} --scene {wildcards.scene} "
        "--scene-dir {params.scene_dir} --out {output.observations} --map-png {output.map} "
        "--stats {output.stats} --config-json {params.config_json:q} 2> {log}"


rule explore_coverage:
    input:
        observations="results/{split}/{scene}/observations.h5",
        glb=scene_file("{split}", "{scene}", ".glb"),
        navgrid=scene_file("{split}", "{scene}", ".navgrid.npz"),
    output:
        "results/{split}/{scene}/exploration_coverage.json",
    params:
        config_json=job_json("explore_coverage"),
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=30,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/explore_coverage/{split}/{scene}.log",
    shell:
        "python -m steps.evaluation.coverage --observations {input.observations} --glb {input.glb} "
        "--navgrid {input.navgrid} --out {output} --config-json {params.config_json:q} 2> {log}"
