# Frontier exploration in the first episode of each scene -> the observation store.


rule explore_scene:
    input:
        content=f"{EPISODES}/{{split}}/content/{{scene}}.json.gz",
        glb=f"{SCENES}/{{split}}/{{scene}}/{{scene}}.glb",
        navgrid=f"{SCENES}/{{split}}/{{scene}}/{{scene}}.navgrid.npz",
    output:
        observations="results/{split}/{scene}/observations.h5",
        map=report("results/{split}/{scene}/exploration_map.png", category="Exploration", subcategory="{split}"),
        stats="results/{split}/{scene}/exploration_stats.json",
    params:
        config_json=stage_json("explore"),
        scene_dir=lambda wildcards, input: os.path.dirname(input.glb),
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
