# Input functions and target lists. Everything that computes lives in steps/; where a stage's
# artifacts live and which config keys its jobs read come from the stage graph (steps/stages.py).
from steps import config as cfg
from steps import stages


wildcard_constraints:
    split="[a-z][a-z0-9_]*",
    scene="[A-Za-z0-9]{11}",
    variant="[a-z][a-z0-9_]*",


WORLD = "results/world"
SCENES = f"{WORLD}/scene_datasets/{config['world']['scene_dataset']}"
EPISODES = f"{WORLD}/episodes"
FIGURES = f"{WORLD}/figures"
BUILTIN = config["simulator"]["backend"] == "builtin"
EVAL_SPLIT = "val"


def scene_names(split):
    return cfg.scene_names(config, split)


def job_json(stage, variant=cfg.BASE_VARIANT):
    """The keys a job of ``stage`` reads, as JSON: a rule param, so only their change reruns it."""
    return stages.job_config_json(config, stage, variant)


def variant_json(stage):
    """:func:`job_json` of the job's ``{variant}`` wildcard (a param function)."""
    return lambda wildcards: job_json(stage, wildcards.variant)


def scene_index(wildcards):
    return cfg.scene_index(config, wildcards.split, wildcards.scene)


def episodes_per_scene(wildcards):
    return config["world"]["splits"][wildcards.split]["episodes_per_scene"]


def scene_file(split, scene, suffix):
    return f"{SCENES}/{split}/{scene}/{scene}{suffix}"


def get_split_episode_files(wildcards):
    return expand(f"{EPISODES}/{{split}}/content/{{scene}}.json.gz", split=wildcards.split, scene=scene_names(wildcards.split))


def get_explore_inputs(wildcards):
    """The episodes, plus the synthetic scene's mesh and grid with the built-in backend (habitat-sim
    reads HM3D's files from ``simulator.habitat.scenes_dir``, which no rule makes)."""
    inputs = {"content": f"{EPISODES}/{wildcards.split}/content/{wildcards.scene}.json.gz"}
    if BUILTIN:
        inputs["glb"] = scene_file(wildcards.split, wildcards.scene, ".glb")
        inputs["navgrid"] = scene_file(wildcards.split, wildcards.scene, ".navgrid.npz")
        inputs["metadata"] = scene_file(wildcards.split, wildcards.scene, ".scene.json")
    return inputs


def explore_scene_dir(wildcards):
    if BUILTIN:
        return os.path.dirname(scene_file(wildcards.split, wildcards.scene, ".glb"))
    return config["simulator"]["habitat"]["scenes_dir"]


def stage_path(stage, split, scene, variant, name):
    """``results/<split>/<scene>/<stage variant>/<name>``: a variant's artifact of a per-scene stage."""
    return f"results/{split}/{scene}/{stages.stage_variant(config, variant, stage)}/{name}"


def world_targets(split):
    return [f"{EPISODES}/{split}/{split}.json.gz"] + expand(
        [f"{FIGURES}/{split}/{{scene}}.topdown.png", f"{FIGURES}/{split}/{{scene}}.goals.png"],
        scene=scene_names(split),
    )


def explore_targets(split):
    names = ["observations.h5", "exploration_stats.json"] + (["exploration_coverage.json"] if BUILTIN else [])
    return [f"results/{split}/{scene}/{name}" for scene in scene_names(split) for name in names]


def mapping_targets(split, variant=cfg.BASE_VARIANT):
    return [
        stage_path("mapping", split, scene, variant, name)
        for scene in scene_names(split)
        for name in ("gaussians.pt", "map_quality.csv")
    ]


def instances_targets(split, variant=cfg.BASE_VARIANT):
    return [
        stage_path("instances", split, scene, variant, name)
        for scene in scene_names(split)
        for name in ("instances.h5", "instances_eval.csv")
    ]


def get_final_targets(wildcards):
    """The furthest real targets of the pipeline: the world of every split, the val exploration,
    and the val maps and instances of every variant."""
    targets = [t for split in config["world"]["splits"] for t in world_targets(split)] if BUILTIN else []
    if EVAL_SPLIT in config["world"]["splits"]:
        targets += explore_targets(EVAL_SPLIT)
        for variant in stages.variants(config):
            new = mapping_targets(EVAL_SPLIT, variant) + instances_targets(EVAL_SPLIT, variant)
            targets += [t for t in new if t not in targets]
    return targets
