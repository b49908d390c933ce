# The episodes of a habitat IIN dataset (dataset.episodes_dir, config/hm3d.yaml): each scene's content
# file cut into its floors (steps/datasets/floors.py), one unit per floor, and the split's index. The
# evaluated stages read these files as they read the synthetic world's.


rule floor_episodes:
    input:
        get_floor_source,
    output:
        f"{DATASET_EPISODES}/{{split}}/content/{{scene}}.json.gz",
    params:
        gap=config["dataset"]["floor_gap"],
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/floor_episodes/{split}/{scene}.log",
    shell:
        "python -m steps.datasets.floors --content {input} --unit {wildcards.scene} --gap {params.gap} "
        "--out {output} 2> {log}"


rule episodes_index:
    input:
        get_dataset_episode_files,
    output:
        f"{DATASET_EPISODES}/{{split}}/{{split}}.json.gz",
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/episodes_index/{split}.log",
    shell:
        "python -m steps.world index --out {output} 2> {log}"
