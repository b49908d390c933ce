# Metrics of a split's episodes: one row per variant with 95% bootstrap intervals. The default
# variant (GaussNav as configured) is the main job's results/{split}/metrics.csv.


rule metrics:
    input:
        episodes=lambda wildcards: variant_scene_files(wildcards.split, cfg.BASE_VARIANT, "navigate", "episodes.csv"),
        goals=lambda wildcards: variant_scene_files(wildcards.split, cfg.BASE_VARIANT, "ground_goals", "goals.csv"),
    output:
        report("results/{split}/metrics.csv", category="Metrics", subcategory="{split}"),
    params:
        seed=config["seed"],
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/metrics/{split}/default.log",
    shell:
        "python -m steps.evaluation.metrics --episodes {input.episodes} --goals {input.goals} --variant default "
        "--seed {params.seed} --out {output} 2> {log}"


rule variant_metrics:
    input:
        episodes=lambda wildcards: variant_scene_files(wildcards.split, wildcards.variant, "navigate", "episodes.csv"),
        goals=lambda wildcards: variant_scene_files(wildcards.split, wildcards.variant, "ground_goals", "goals.csv"),
    output:
        report("results/{split}/{variant}/metrics.csv", category="Metrics", subcategory="{split}"),
    params:
        seed=config["seed"],
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/metrics/{split}/{variant}.log",
    shell:
        "python -m steps.evaluation.metrics --episodes {input.episodes} --goals {input.goals} "
        "--variant {wildcards.variant} --seed {params.seed} --out {output} 2> {log}"


TABLES = ("main_results", "ablations", "error_analysis", "classifier", "nvs", "instance_counts", "rendering_quality",
          "efficiency")


rule tables:
    input:
        get_tables_inputs,
    output:
        [f"results/{{split}}/tables/{name}.{ext}" for name in TABLES for ext in ("csv", "md")],
    params:
        manifest=lambda wildcards: json.dumps(tables_manifest(wildcards.split), sort_keys=True),
        seed=config["seed"],
        out_dir=lambda wildcards: f"results/{wildcards.split}/tables",
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/tables/{split}.log",
    shell:
        "python -m steps.evaluation.tables --manifest-json {params.manifest:q} --out-dir {params.out_dir} "
        "--seed {params.seed} 2> {log}"


rule report:
    input:
        tables=[f"results/{{split}}/tables/{name}.md" for name in TABLES],
        metrics="results/{split}/metrics.csv",
        scene_files=lambda wildcards: [f"results/{wildcards.split}/{scene}/default/{name}" for scene in scene_names(wildcards.split)
                                       for name in ("navmap.npz", "episodes.csv", "trajectories.csv", "goals.csv", "agent.csv",
                                                    "matches.png", "renders.png", "map_quality.png", "instances.png")],
        confusion="results/{split}/default/classifier_confusion.png",
        content=lambda wildcards: expand(f"{EPISODES}/{wildcards.split}/content/{{scene}}.json.gz",
                                         scene=scene_names(wildcards.split)),
    output:
        "results/{split}/report/index.html",
    params:
        config_json=lambda wildcards: json.dumps({"variants": config["variants"]}, sort_keys=True),
        results=lambda wildcards: f"results/{wildcards.split}",
        episodes_root=EPISODES,
        scenes=lambda wildcards: " ".join(scene_names(wildcards.split)),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/report/{split}.log",
    shell:
        "python -m steps.evaluation.report --results {params.results} --split {wildcards.split} --out {output} "
        "--episodes-root {params.episodes_root} --scenes {params.scenes} --config-json {params.config_json:q} 2> {log}"


rule scene_quality:
    input:
        get_scene_quality_inputs,
    output:
        csv="results/{split}/tables/scene_quality.csv",
        markdown="results/{split}/tables/scene_quality.md",
    params:
        scenes=lambda wildcards: " ".join(scene_names(wildcards.split)),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/scene_quality/{split}.log",
    shell:
        "python -m steps.evaluation.scene_quality --split {wildcards.split} --scenes {params.scenes} "
        "--csv {output.csv} --markdown {output.markdown} 2> {log}"
