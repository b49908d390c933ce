# Input functions and shared settings. Everything that computes lives in steps/.
from steps import config as cfg


wildcard_constraints:
    split="[a-z][a-z0-9_]*",
    scene="[A-Za-z0-9]{11}",
    variant="[a-z][a-z0-9_]*",


WORLD = "results/world"
SCENES = f"{WORLD}/scene_datasets/{config['world']['scene_dataset']}"
EPISODES = f"{WORLD}/episodes"
FIGURES = f"{WORLD}/figures"


def scene_names(split):
    return cfg.scene_names(config, split)


def stage_json(stage, variant=cfg.BASE_VARIANT):
    """The stage's config subset as JSON: a rule param, so a config change reruns the rule."""
    return cfg.stage_config_json(config, variant, stage)


def get_split_episode_files(wildcards):
    return expand(f"{EPISODES}/{{split}}/content/{{scene}}.json.gz", split=wildcards.split, scene=scene_names(wildcards.split))


def world_targets(split):
    return [f"{EPISODES}/{split}/{split}.json.gz"] + expand(
        [f"{FIGURES}/{split}/{{scene}}.topdown.png", f"{FIGURES}/{split}/{{scene}}.goals.png"],
        scene=scene_names(split),
    )


def explore_targets(split):
    return expand(
        ["results/{split}/{scene}/observations.h5", "results/{split}/{scene}/exploration_stats.json"],
        split=split,
        scene=scene_names(split),
    )


def map_targets(split, variant=cfg.BASE_VARIANT):
    return expand(
        ["results/{split}/{scene}/{variant}/gaussians.pt", "results/{split}/{scene}/{variant}/map_quality.csv"],
        split=split,
        scene=scene_names(split),
        variant=cfg.stage_variant(config, variant, "map"),
    )


EVAL_SPLIT = "val"


def get_final_targets(wildcards):
    """The furthest real targets of the pipeline: the world of every split, the val exploration and maps."""
    targets = [t for split in config["world"]["splits"] for t in world_targets(split)]
    if EVAL_SPLIT in config["world"]["splits"]:
        targets += explore_targets(EVAL_SPLIT) + map_targets(EVAL_SPLIT)
    return targets
