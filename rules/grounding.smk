# Grounding: the instance the matcher selected -> a 3D goal (centre and box) per episode. The
# observation store's true boxes and the instances' truth table fill evaluation columns only (and
# give the goal itself in the gt_goal ablation, grounding.source: oracle_goal). goal_candidates.csv
# grounds the match ranking's first instances alike: the fallbacks of a verifying agent.


rule ground_goals:
    input:
        content=f"{EPISODES}/{{split}}/content/{{scene}}.json.gz",
        selections=lambda wildcards: stage_path("match_goals", wildcards.split, wildcards.scene, wildcards.variant, "selections.csv"),
        instances=lambda wildcards: stage_path("instances", wildcards.split, wildcards.scene, wildcards.variant, "instances.h5"),
        truth=lambda wildcards: stage_path("instances", wildcards.split, wildcards.scene, wildcards.variant, "instances_truth.csv"),
        checkpoint=lambda wildcards: stage_path("mapping", wildcards.split, wildcards.scene, wildcards.variant, "gaussians.pt"),
        observations="results/{split}/{scene}/observations.h5",
    output:
        goals="results/{split}/{scene}/{variant}/goals.csv",
        candidates="results/{split}/{scene}/{variant}/goal_candidates.csv",
    params:
        config_json=variant_json("ground_goals"),
    resources:
        mem_mb=attempt_mem_mb(2000),
        runtime=15,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/ground_goals/{split}/{scene}/{variant}.log",
    shell:
        "python -m steps.grounding --episodes {input.content} --selections {input.selections} "
        "--instances {input.instances} --checkpoint {input.checkpoint} --observations {input.observations} "
        "--truth {input.truth} --out {output.goals} --out-candidates {output.candidates} --config-json {params.config_json:q} 2> {log}"
