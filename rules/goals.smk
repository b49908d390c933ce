# The goal images of a scene's episodes, as the agent's goal sensor shows them (one per distinct goal
# image): what the classifier reads and the matcher compares with the instance renders.


rule goal_images:
    input:
        unpack(get_goal_images_inputs),
    output:
        "results/{split}/{scene}/goal_images.h5",
    params:
        config_json=job_json("goal_images"),
        scene_dir=explore_scene_dir,
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=30,
        gpu=gpu_count("goal_images"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/goal_images/{split}/{scene}.log",
    shell:
        "python -m steps.goals --episodes {input.content} --scene-dir {params.scene_dir} --split {wildcards.split} "
        "--out {output} --config-json {params.config_json:q} 2> {log}"
