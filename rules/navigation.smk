# Gaussian navigation: the bird's-eye map projected from the Semantic Gaussians, then the agent runs
# every episode of a scene towards its grounded goal (docs/navigation.md). The episodes table holds
# habitat-lab's metrics per episode; the trajectories table every pose.


rule navmap:
    input:
        checkpoint=lambda wildcards: stage_path("mapping", wildcards.split, wildcards.scene, wildcards.variant, "gaussians.pt"),
        observations="results/{split}/{scene}/observations.h5",
    output:
        navmap="results/{split}/{scene}/{variant}/navmap.npz",
        figure=report("results/{split}/{scene}/{variant}/navmap.png", category="Navigation", subcategory="{split}"),
    params:
        config_json=variant_json("navmap"),
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=30,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/navmap/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/navmap/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.navmap --checkpoint {input.checkpoint} --observations {input.observations} "
        "--out {output.navmap} --figure {output.figure} --config-json {params.config_json:q} 2> {log}"


rule navigate:
    input:
        unpack(get_navigate_inputs),
    output:
        episodes="results/{split}/{scene}/{variant}/episodes.csv",
        trajectories="results/{split}/{scene}/{variant}/trajectories.csv",
        agent="results/{split}/{scene}/{variant}/agent.csv",
    params:
        config_json=variant_json("navigate"),
        episodes_root=EPISODES,
        scene_dir=explore_scene_dir,
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=120,
        gpu=gpu_count("navigate"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/navigate/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/navigate/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.navigation --episodes-root {params.episodes_root} --split {wildcards.split} --scene {wildcards.scene} "
        "--scene-dir {params.scene_dir} --agent gaussnav --navmap {input.navmap} --goals {input.goals} "
        "--goal-candidates {input.goal_candidates} --goal-images {input.goal_images} "
        "--out-metrics {output.episodes} --out-trajectories {output.trajectories} --out-agent {output.agent} "
        "--no-progress --config-json {params.config_json:q} 2> {log}"
