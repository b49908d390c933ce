# Matching: local features of every instance render and of every goal image (once each, cached per
# scene), then per episode the goal image against the renders of its candidate instances -> match
# tables and the selected instance i_max (docs/matching.md). The random and oracle matchers read no
# features; the oracle (evaluation only) reads the instances' truth table.


rule render_features:
    input:
        lambda wildcards: stage_path("render_instances", wildcards.split, wildcards.scene, wildcards.variant, "renders.h5"),
    output:
        "results/{split}/{scene}/{variant}/render_features.h5",
    params:
        config_json=variant_json("render_features"),
    threads: 1  # per-scene job: two scenes side by side on 2 cores beat one scene on two threads
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=60,
        gpu=gpu_count("render_features"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/render_features/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/render_features/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.matching features --images {input} --kind renders --out {output} "
        "--config-json {params.config_json:q} 2> {log}"


rule goal_features:
    input:
        "results/{split}/{scene}/goal_images.h5",
    output:
        "results/{split}/{scene}/{variant}/goal_features.h5",
    params:
        config_json=variant_json("goal_features"),
    threads: 1  # per-scene job: two scenes side by side on 2 cores beat one scene on two threads
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=30,
        gpu=gpu_count("goal_features"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/goal_features/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/goal_features/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.matching features --images {input} --kind goals --out {output} "
        "--config-json {params.config_json:q} 2> {log}"


rule match_goals:
    input:
        unpack(get_match_inputs),
    output:
        matches="results/{split}/{scene}/{variant}/matches.csv",
        selections="results/{split}/{scene}/{variant}/selections.csv",
        summary="results/{split}/{scene}/{variant}/matching_summary.json",
        figure=report("results/{split}/{scene}/{variant}/matches.png", category="Matching", subcategory="{split}"),
    params:
        config_json=variant_json("match_goals"),
        optional=match_optional_args,
    threads: 2  # LightGlue per episode: the stage reports its latency (2 s per episode on 2 cores; 1 thread doubles it)
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=60,
        gpu=gpu_count("match_goals"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/match_goals/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/match_goals/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.matching match --goal-images {input.goal_images} --instances {input.instances} "
        "{params.optional} --out-matches {output.matches} --out-selections {output.selections} "
        "--summary {output.summary} --figure {output.figure} --config-json {params.config_json:q} 2> {log}"
