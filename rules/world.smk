# The embedded world: synthetic HM3D-like scenes and IIN episodes in habitat's file layouts.
# A scene job reads its own index and the scene settings, never the other scenes of its split.


rule world_scene:
    output:
        glb=scene_file("{split}", "{scene}", ".glb"),
        semantic=scene_file("{split}", "{scene}", ".semantic.txt"),
        navgrid=scene_file("{split}", "{scene}", ".navgrid.npz"),
        metadata=scene_file("{split}", "{scene}", ".scene.json"),
        semantic_glb=scene_file("{split}", "{scene}", ".semantic.glb"),
        stage_config=scene_file("{split}", "{scene}", ".stage_config.json"),
    params:
        config_json=job_json("world_scene"),
        index=scene_index,
        out_dir=lambda wildcards, output: os.path.dirname(output.glb),
    resources:
        mem_mb=attempt_mem_mb(2000),
        runtime=30,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world_scene/{split}/{scene}.log",
    benchmark:
        "benchmarks/world_scene/{split}/{scene}.tsv"
    shell:
        "python -m steps.world scene --split {wildcards.split} --scene {wildcards.scene} --index {params.index} "
        "--out-dir {params.out_dir} --config-json {params.config_json:q} 2> {log}"


rule world_episodes:
    input:
        glb=rules.world_scene.output.glb,
        navgrid=rules.world_scene.output.navgrid,
        metadata=rules.world_scene.output.metadata,
    output:
        content=f"{WORLD_EPISODES}/{{split}}/content/{{scene}}.json.gz",
        topdown=report(f"{FIGURES}/{{split}}/{{scene}}.topdown.png", category="World", subcategory="{split}"),
        goals=report(f"{FIGURES}/{{split}}/{{scene}}.goals.png", category="World", subcategory="{split}"),
    params:
        config_json=job_json("world_episodes"),
        index=scene_index,
        episodes=episodes_per_scene,
        scene_dir=lambda wildcards, input: os.path.dirname(input.glb),
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=90,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world_episodes/{split}/{scene}.log",
    benchmark:
        "benchmarks/world_episodes/{split}/{scene}.tsv"
    shell:
        "python -m steps.world episodes --split {wildcards.split} --scene {wildcards.scene} --index {params.index} "
        "--episodes {params.episodes} --scene-dir {params.scene_dir} --out {output.content} "
        "--topdown {output.topdown} --goal-sheet {output.goals} --config-json {params.config_json:q} 2> {log}"


rule world_index:
    input:
        get_split_episode_files,
    output:
        f"{WORLD_EPISODES}/{{split}}/{{split}}.json.gz",
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world_index/{split}.log",
    shell:
        "python -m steps.world index --out {output} 2> {log}"


rule world:
    input:
        [t for split in config["world"]["splits"] for t in world_targets(split)],


rule world_dataset_config:
    output:
        f"{SCENES}/{config['world']['scene_dataset']}.scene_dataset_config.json",
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world_dataset_config/dataset.log",
    shell:
        "python -m steps.world.habitat_files --out {output} 2> {log}"


rule world_stats:
    input:
        get_world_stats_inputs,
    output:
        csv=WORLD_STATS[0],
        markdown=WORLD_STATS[1],
    params:
        rows=world_stats_rows(),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world_stats/world.log",
    benchmark:
        "benchmarks/world_stats/world.tsv"
    shell:
        "python -m steps.world stats {params.rows} --csv {output.csv} --markdown {output.markdown} 2> {log}"
