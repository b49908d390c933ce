# Per-instance renders from the Semantic Gaussians: each instance's best training views, augmented by
# the paper's novel view synthesis about the object (docs/renders.md). With renders.gt_renders (an
# oracle ablation) the simulator renders the same poses, so the scene's files are inputs too.


rule render_instances:
    input:
        unpack(get_render_inputs),
    output:
        renders="results/{split}/{scene}/{variant}/renders.h5",
        figure=report("results/{split}/{scene}/{variant}/renders.png", category="Renders", subcategory="{split}"),
    params:
        config_json=variant_json("render_instances"),
        gt_args=render_gt_args,
    threads: 1  # per-scene job: two scenes side by side on 2 cores beat one scene on two threads
    resources:
        mem_mb=attempt_mem_mb(4000),
        runtime=60,
        gpu=gpu_count("render_instances"),
    conda:
        "envs/gaussnav.yaml"
    log:
        "logs/render_instances/{split}/{scene}/{variant}.log",
    benchmark:
        "benchmarks/render_instances/{split}/{scene}/{variant}.tsv"
    shell:
        "python -m steps.renders --checkpoint {input.checkpoint} --instances {input.instances} "
        "--observations {input.observations} --out {output.renders} --figure {output.figure} {params.gt_args} "
        "--no-progress --config-json {params.config_json:q} 2> {log}"
