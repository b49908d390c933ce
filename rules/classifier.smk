# The goal-image classifier (docs/classifier.md): goal-like views of every train scene rendered with
# the episode generator's rules, a torchvision network trained on them (held-out objects for early
# stopping), its predictions for every goal image of an evaluation scene, and (evaluation only) its
# accuracy per category. It reads the world and its own config section only.
CLASSIFIER_SPLIT = "train"


rule classifier_views:
    input:
        glb=scene_file(CLASSIFIER_SPLIT, "{scene}", ".glb"),
        navgrid=scene_file(CLASSIFIER_SPLIT, "{scene}", ".navgrid.npz"),
        metadata=scene_file(CLASSIFIER_SPLIT, "{scene}", ".scene.json"),
    output:
        views=f"results/{CLASSIFIER_SPLIT}/{{scene}}/{{variant}}/classifier_views.h5",
        sheet=report(f"results/{CLASSIFIER_SPLIT}/{{scene}}/{{variant}}/classifier_views.png", category="Classifier"),
    params:
        config_json=variant_json("classifier_views"),
        split=CLASSIFIER_SPLIT,
        index=lambda wildcards: cfg.scene_index(config, CLASSIFIER_SPLIT, wildcards.scene),
        scene_dir=lambda wildcards, input: os.path.dirname(input.glb),
    resources:
        mem_mb=attempt_mem_mb(3000),
        runtime=60,
    conda:
        "envs/gaussnav.yaml"
    log:
        f"logs/classifier_views/{CLASSIFIER_SPLIT}/{{scene}}/{{variant}}.log",
    benchmark:
        f"benchmarks/classifier_views/{CLASSIFIER_SPLIT}/{{scene}}/{{variant}}.tsv"
    shell:
        "python -m steps.world goal-views --split {params.split} --scene {wildcards.scene} "
        "--index {params.index} --scene-dir {params.scene_dir} --out {output.views} --sheet {output.sheet} "
        "--no-progress --config-json {params.config_json:q} 2> {log}"


rule train_classifier:
    input:
        lambda wildcards: [stage_path("classifier_views", CLASSIFIER_SPLIT, scene, wildcards.variant, "classifier_views.h5")
                           for scene in scene_names(CLASSIFIER_SPLIT)],
    output:
        model="results/classifier/{variant}/goal_classifier.pt",
        history="results/classifier/{variant}/training.csv",
    params:
        config_json=variant_json("train_classifier"),
    threads: 2
    resources:
        mem_mb=attempt_mem_mb(4000),
        runtime=120,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/train_classifier/{variant}.log",
    benchmark:
        "benchmarks/train_classifier/{variant}.tsv"
    shell:
        "python -m steps.classifier train --views {input} --out-model {output.model} --out-history {output.history} "
        "--threads {threads} --no-progress --config-json {params.config_json:q} 2> {log}"


rule classify_goals:
    input:
        model=lambda wildcards: classifier_path(wildcards.variant, "goal_classifier.pt"),
        goal_images="results/{split}/{scene}/goal_images.h5",
    output:
        "results/{split}/{scene}/{variant}/goal_predictions.csv",
    params:
        config_json=variant_json("classify_goals"),
    threads: 1
    resources:
        mem_mb=attempt_mem_mb(2000),
        runtime=15,
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/classify_goals/{split}/{scene}/{variant}.log",
    shell:
        "python -m steps.classifier predict --model {input.model} --goal-images {input.goal_images} "
        "--out {output} --threads {threads} --config-json {params.config_json:q} 2> {log}"


rule classifier_report:
    input:
        predictions=lambda wildcards: variant_scene_files(wildcards.split, wildcards.variant, "classify_goals", "goal_predictions.csv"),
        goal_images=lambda wildcards: expand("results/{split}/{scene}/goal_images.h5", split=wildcards.split,
                                             scene=scene_names(wildcards.split)),
    output:
        table=report("results/{split}/{variant}/classifier_accuracy.csv", category="Classifier", subcategory="{split}"),
        figure=report("results/{split}/{variant}/classifier_confusion.png", category="Classifier", subcategory="{split}"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/classifier_report/{split}/{variant}.log",
    shell:
        "python -m steps.classifier report --predictions {input.predictions} --goal-images {input.goal_images} "
        "--out-csv {output.table} --out-png {output.figure} --title '{wildcards.split} / {wildcards.variant}' 2> {log}"
