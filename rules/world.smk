# The embedded world: synthetic HM3D-like scenes and IIN episodes in habitat's file layouts.


rule generate_scene:
    output:
        glb=f"{SCENES}/{{split}}/{{scene}}/{{scene}}.glb",
        semantic=f"{SCENES}/{{split}}/{{scene}}/{{scene}}.semantic.txt",
        navgrid=f"{SCENES}/{{split}}/{{scene}}/{{scene}}.navgrid.npz",
        metadata=f"{SCENES}/{{split}}/{{scene}}/{{scene}}.scene.json",
    params:
        config_json=stage_json("world"),
        out_dir=lambda wildcards, output: os.path.dirname(output.glb),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world/{split}/{scene}.scene.log",
    benchmark:
        "benchmarks/world/{split}/{scene}.scene.tsv"
    shell:
        "python -m steps.world scene --split {wildcards.split} --scene {wildcards.scene} "
        "--out-dir {params.out_dir} --config-json {params.config_json:q} 2> {log}"


rule generate_episodes:
    input:
        glb=rules.generate_scene.output.glb,
        navgrid=rules.generate_scene.output.navgrid,
        metadata=rules.generate_scene.output.metadata,
    output:
        content=f"{EPISODES}/{{split}}/content/{{scene}}.json.gz",
        topdown=report(f"{FIGURES}/{{split}}/{{scene}}.topdown.png", category="World", subcategory="{split}"),
        goals=report(f"{FIGURES}/{{split}}/{{scene}}.goals.png", category="World", subcategory="{split}"),
    params:
        config_json=stage_json("world"),
        scene_dir=lambda wildcards, input: os.path.dirname(input.glb),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world/{split}/{scene}.episodes.log",
    benchmark:
        "benchmarks/world/{split}/{scene}.episodes.tsv"
    shell:
        "python -m steps.world episodes --split {wildcards.split} --scene {wildcards.scene} "
        "--scene-dir {params.scene_dir} --out {output.content} --topdown {output.topdown} "
        "--goal-sheet {output.goals} --config-json {params.config_json:q} 2> {log}"


rule index_episodes:
    input:
        get_split_episode_files,
    output:
        f"{EPISODES}/{{split}}/{{split}}.json.gz",
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/world/{split}/index.log",
    shell:
        "python -m steps.world index --out {output} 2> {log}"


rule world:
    input:
        [t for split in config["world"]["splits"] for t in world_targets(split)],
