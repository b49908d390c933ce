# Input functions and target lists. Everything that computes lives in steps/; where a stage's
# artifacts live and which config keys its jobs read come from the stage graph (steps/stages.py).
import functools
import json
import shlex

from steps import config as cfg
from steps import stages
from steps.datasets import floors


wildcard_constraints:
    split="[a-z][a-z0-9_]*",
    scene="[A-Za-z0-9]{11}(_f[0-9]+)?",  # a SceneID, or one floor of a dataset scene
    variant="[a-z][a-z0-9_]*",


WORLD = "results/world"
SCENES = f"{WORLD}/scene_datasets/{config['world']['scene_dataset']}"
WORLD_EPISODES = f"{WORLD}/episodes"  # the synthetic world's episodes (world_episodes, world_index)
FIGURES = f"{WORLD}/figures"
BUILTIN = config["simulator"]["backend"] == "builtin"
EVAL_SPLIT = "val"
# A habitat IIN dataset folder (config/hm3d.yaml): its splits' scenes are split into floors under
# DATASET_EPISODES (rule floor_episodes), and those files are the episodes every stage reads.
DATASET = config["dataset"]["episodes_dir"]
DATASET_SPLITS = tuple(config["dataset"]["splits"]) if DATASET else ()
DATASET_EPISODES = "results/episodes"
EPISODES = DATASET_EPISODES if DATASET else WORLD_EPISODES  # the evaluated episodes


def dataset_split_dir(split):
    return os.path.join(DATASET, split)


@functools.lru_cache(maxsize=None)
def dataset_units(split):
    """``{unit: SceneID}`` of a dataset split: each scene's floors (steps/datasets/floors.py), read from
    the dataset's content files when the workflow is parsed (they are inputs, made by no rule)."""
    content = os.path.join(dataset_split_dir(split), "content")
    if not os.path.isdir(content):
        raise ValueError(f"config key 'dataset.episodes_dir': {content} does not exist (split '{split}' of "
                         f"dataset.splits; docs/habitat.md lists the downloads)")
    units = {}
    for name in sorted(os.listdir(content)):
        if name.endswith(".json.gz"):
            for unit in floors.scene_units(os.path.join(content, name), config["dataset"]["floor_gap"]):
                units[unit] = floors.scene_of_unit(unit)
    if not units:
        raise ValueError(f"config key 'dataset.episodes_dir': {content} holds no <SceneID>.json.gz files")
    return units


def scene_names(split):
    """The units of a split: a dataset split's floors, or the synthetic world's scenes."""
    if split in DATASET_SPLITS:
        return list(dataset_units(split))
    return cfg.scene_names(config, split)


def world_scene_names(split):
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
    return expand(f"{WORLD_EPISODES}/{{split}}/content/{{scene}}.json.gz", split=wildcards.split,
                  scene=world_scene_names(wildcards.split))


def get_dataset_episode_files(wildcards):
    return expand(f"{DATASET_EPISODES}/{{split}}/content/{{unit}}.json.gz", split=wildcards.split,
                  unit=scene_names(wildcards.split))


def get_floor_source(wildcards):
    """The dataset content file a floor unit is cut from."""
    units = dataset_units(wildcards.split)
    if wildcards.scene not in units:
        raise ValueError(f"{wildcards.scene} is not a floor of dataset split '{wildcards.split}' (known: {sorted(units)})")
    return os.path.join(dataset_split_dir(wildcards.split), "content", f"{units[wildcards.scene]}.json.gz")


def get_explore_inputs(wildcards):
    """The episodes, plus the synthetic scene's mesh and grid with the built-in backend (habitat-sim
    reads HM3D's files from ``simulator.habitat.scenes_dir``, which no rule makes)."""
    inputs = {"content": f"{EPISODES}/{wildcards.split}/content/{wildcards.scene}.json.gz"}
    if BUILTIN:
        inputs["glb"] = scene_file(wildcards.split, wildcards.scene, ".glb")
        inputs["navgrid"] = scene_file(wildcards.split, wildcards.scene, ".navgrid.npz")
        inputs["metadata"] = scene_file(wildcards.split, wildcards.scene, ".scene.json")
    return inputs


def get_goal_images_inputs(wildcards):
    """The episodes, plus the synthetic scene's files with the built-in backend (as ``explore``)."""
    return get_explore_inputs(wildcards)


def get_render_inputs(wildcards):
    """The map, its instances and the store; with ``renders.gt_renders`` also the scene for the simulator."""
    w = wildcards
    inputs = {
        "checkpoint": stage_path("mapping", w.split, w.scene, w.variant, "gaussians.pt"),
        "instances": stage_path("instances", w.split, w.scene, w.variant, "instances.h5"),
        "observations": f"results/{w.split}/{w.scene}/observations.h5",
    }
    if variant_section(w.variant, "renders")["gt_renders"]:
        inputs.update(get_explore_inputs(w))
    return inputs


def render_gt_args(wildcards, input):
    """``--scene-dir`` and ``--episodes`` when the simulator renders (``renders.gt_renders``)."""
    if "content" not in input.keys():
        return ""
    return f"--scene-dir {explore_scene_dir(wildcards)} --episodes {input.content}"


def get_navigate_inputs(wildcards):
    w = wildcards
    inputs = {
        "navmap": stage_path("navmap", w.split, w.scene, w.variant, "navmap.npz"),
        "goals": stage_path("ground_goals", w.split, w.scene, w.variant, "goals.csv"),
        "goal_candidates": stage_path("ground_goals", w.split, w.scene, w.variant, "goal_candidates.csv"),
        "goal_images": f"results/{w.split}/{w.scene}/goal_images.h5",
        "index": f"{EPISODES}/{w.split}/{w.split}.json.gz",
    }
    inputs.update(get_explore_inputs(w))
    return inputs


FEATURE_MATCHERS = ("disk_lightglue", "sift")  # matchers that read local features (random, oracle do not)


def get_match_inputs(wildcards):
    """Goal images and instances; the feature stores and renders for a feature matcher (and the map when
    it localizes the goal camera); the classifier's
    predictions when it is on; the instances' truth table for the oracle matcher (evaluation only)."""
    w = wildcards
    matching = variant_section(w.variant, "matching")
    inputs = {
        "goal_images": f"results/{w.split}/{w.scene}/goal_images.h5",
        "instances": stage_path("instances", w.split, w.scene, w.variant, "instances.h5"),
    }
    if matching["matcher"] in FEATURE_MATCHERS:
        inputs["renders"] = stage_path("render_instances", w.split, w.scene, w.variant, "renders.h5")
        inputs["render_features"] = stage_path("render_features", w.split, w.scene, w.variant, "render_features.h5")
        inputs["goal_features"] = stage_path("goal_features", w.split, w.scene, w.variant, "goal_features.h5")
        if matching["localize"]["enabled"]:
            inputs["gaussians"] = stage_path("mapping", w.split, w.scene, w.variant, "gaussians.pt")
    if matching["use_classifier"]:
        inputs["predictions"] = stage_path("classify_goals", w.split, w.scene, w.variant, "goal_predictions.csv")
    if matching["matcher"] == "oracle":
        inputs["oracle_table"] = stage_path("instances", w.split, w.scene, w.variant, "instances_truth.csv")
    return inputs


def match_optional_args(wildcards, input):
    """The match command's options for the inputs :func:`get_match_inputs` chose."""
    flags = {"renders": "--renders", "render_features": "--render-features", "goal_features": "--goal-features",
             "predictions": "--predictions", "oracle_table": "--oracle-table", "gaussians": "--gaussians"}
    return " ".join(f"{flag} {input[key]}" for key, flag in flags.items() if key in input.keys())


def variant_section(variant, section):
    """A section of the variant's effective config (for input functions that depend on a setting)."""
    return cfg.variant_config(config, variant)[section]


def explore_scene_dir(wildcards):
    if BUILTIN:
        return os.path.dirname(scene_file(wildcards.split, wildcards.scene, ".glb"))
    return config["simulator"]["habitat"]["scenes_dir"]


def stage_path(stage, split, scene, variant, name):
    """``results/<split>/<scene>/<stage variant>/<name>``: a variant's artifact of a per-scene stage."""
    return f"results/{split}/{scene}/{stages.stage_variant(config, variant, stage)}/{name}"


def variant_scene_files(split, variant, stage, name):
    """A variant's artifact ``name`` of ``stage`` for every scene of ``split``."""
    return [stage_path(stage, split, scene, variant, name) for scene in scene_names(split)]


def classifier_path(variant, name):
    """``results/classifier/<stage variant>/<name>``: the variant's trained classifier."""
    return f"results/classifier/{stages.stage_variant(config, variant, 'train_classifier')}/{name}"


def table_variants(role):
    """The variants of a table role (``tables.<role>``), each checked to be configured."""
    names = config["tables"][role]
    known = set(stages.variants(config))
    unknown = [v for v in names if v not in known]
    if unknown:
        raise ValueError(f"config key 'tables.{role}': variants {unknown} are not configured (known: {sorted(known)})")
    return names


def navigation_table_variants():
    return list(dict.fromkeys(table_variants("main") + table_variants("ablations") + table_variants("error_analysis")))


def localization_table_variants():
    roles = config["tables"]["classifier"]
    named = [v for v in (roles["with"], roles["without"]) if v]
    unknown = [v for v in named if v not in stages.variants(config)]
    if unknown:
        raise ValueError(f"config key 'tables.classifier': variants {unknown} are not configured")
    return list(dict.fromkeys(table_variants("nvs") + named))


def tables_manifest(split):
    """What ``python -m steps.evaluation.tables`` reads (its docstring): per role the variants and files."""
    def files(variant, stage, name):
        return variant_scene_files(split, variant, stage, name)

    navigation = {v: {"episodes": files(v, "navigate", "episodes.csv"), "goals": files(v, "ground_goals", "goals.csv")}
                  for v in navigation_table_variants()}
    localization = {v: {"goals": files(v, "ground_goals", "goals.csv")} for v in localization_table_variants()}
    tables = config["tables"]
    return {
        "split": split, "labels": tables["labels"], "reference": tables["reference"],
        "roles": {k: tables[k] for k in ("main", "ablations", "error_analysis", "nvs", "classifier")},
        "navigation": navigation, "localization": localization,
        "instances": {v: files(v, "instances", "instances_eval.csv") for v in table_variants("instances")},
        "map_quality": files(cfg.BASE_VARIANT, "mapping", "map_quality.csv"), "benchmarks": "benchmarks",
    }


def get_tables_inputs(wildcards):
    """Every file of the manifest (so Snakemake builds them first)."""
    manifest = tables_manifest(wildcards.split)
    inputs = [p for role in ("navigation", "localization") for a in manifest[role].values() for ps in a.values() for p in ps]
    inputs += [p for ps in manifest["instances"].values() for p in ps] + manifest["map_quality"]
    inputs += [f"results/{wildcards.split}/{v}/metrics.csv" for v in navigation_table_variants() if v != cfg.BASE_VARIANT]
    return list(dict.fromkeys(inputs))


WORLD_STATS = [f"{WORLD}/tables/world_stats.csv", f"{WORLD}/tables/world_stats.md"]


def reference_episodes(reference):
    """A ``world.stats.reference`` entry's episodes root; relative paths are from the repository root."""
    return os.path.join(workflow.basedir, reference["episodes"])


def world_stats_rows():
    """``world_stats``'s ``--row`` specs: the configured real datasets, then each of our splits with its scene files."""
    rows = [f"{r['label']}={reference_episodes(r)}:{r['split']}" for r in config["world"]["stats"]["reference"]]
    rows += [f"our {split}={WORLD_EPISODES}:{split}:{SCENES}" for split in config["world"]["splits"]]
    return " ".join(f"--row {shlex.quote(row)}" for row in rows)


def get_world_stats_inputs(wildcards):
    reference = [f"{reference_episodes(r)}/{r['split']}/{r['split']}.json.gz" for r in config["world"]["stats"]["reference"]]
    ours = [f"{WORLD_EPISODES}/{split}/{split}.json.gz" for split in config["world"]["splits"]]
    scenes = [
        scene_file(split, scene, suffix)
        for split in config["world"]["splits"]
        for scene in world_scene_names(split)
        for suffix in (".scene.json", ".glb")
    ]
    return reference + ours + scenes


def get_scene_quality_inputs(wildcards):
    """Each scene's exploration reports (coverage with the built-in backend only) and default map quality."""
    names = ["exploration_stats.json"] + (["exploration_coverage.json"] if BUILTIN else [])
    scenes = scene_names(wildcards.split)
    return [f"results/{wildcards.split}/{scene}/{name}" for scene in scenes for name in names] + [
        stage_path("mapping", wildcards.split, scene, cfg.BASE_VARIANT, "map_quality.csv") for scene in scenes
    ]


def world_targets(split):
    dataset_config = f"{SCENES}/{config['world']['scene_dataset']}.scene_dataset_config.json"
    return [f"{WORLD_EPISODES}/{split}/{split}.json.gz", dataset_config] + WORLD_STATS + expand(
        [f"{FIGURES}/{split}/{{scene}}.topdown.png", f"{FIGURES}/{split}/{{scene}}.goals.png"],
        scene=world_scene_names(split),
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
    """The main job and what a researcher inspects beside it: the world of every split, the val
    exploration, maps (with their per-scene quality table), instances and classifier report, and ``results/val/metrics.csv`` (the default
    variant). The variants' metrics and the tables are the ``tables`` target."""
    targets = [t for split in config["world"]["splits"] for t in world_targets(split)] if BUILTIN else []
    if EVAL_SPLIT in config["world"]["splits"] or EVAL_SPLIT in DATASET_SPLITS:
        targets += explore_targets(EVAL_SPLIT)
        targets += mapping_targets(EVAL_SPLIT) + instances_targets(EVAL_SPLIT)
        targets += [f"results/{EVAL_SPLIT}/{cfg.BASE_VARIANT}/classifier_accuracy.csv", f"results/{EVAL_SPLIT}/metrics.csv",
                    f"results/{EVAL_SPLIT}/tables/scene_quality.csv"]
    return targets


# ----------------------------------------------------------------------------- resources
# Rules declare portable resources only (threads, mem_mb, runtime in minutes, gpu); partitions and
# accounts belong to a profile (config/profiles/). Memory scales with the attempt, so a job retried
# after running out of memory (the SLURM profile's `retries`) asks for 2x, then 3x.


def attempt_mem_mb(base):
    """``mem_mb`` of a rule: ``base`` MB at the first attempt, ``base * attempt`` at later ones."""
    return lambda wildcards, attempt: base * attempt


# The config key of each stage's torch device (steps/device.py: auto | cpu | cuda).
STAGE_DEVICES = {
    "mapping": "mapping.device",
    "render_instances": "renders.device",
    "render_features": "matching.device",
    "goal_features": "matching.device",
    "match_goals": "matching.device",
    "navigate": "matching.device",
}
SIMULATOR_STAGES = ("explore", "goal_images", "navigate")  # habitat-sim renders these on the GPU


def _config_value(c, dotted):
    for part in dotted.split("."):
        c = c[part]
    return c


def stage_uses_gpu(stage, variant=cfg.BASE_VARIANT):
    """Whether a job of ``stage`` (in ``variant``) may run on CUDA: habitat-sim renders, or a torch part
    whose device is auto or cuda (DISK only for the disk matchers, LightGlue only for disk_lightglue,
    the verifying agent only when verification is on)."""
    c = cfg.variant_config(config, variant)
    if not BUILTIN and (stage in SIMULATOR_STAGES or (stage == "render_instances" and c["renders"]["gt_renders"])):
        return True
    key = STAGE_DEVICES.get(stage)
    if key is None or _config_value(c, key) == "cpu":
        return False
    matcher = c["matching"]["matcher"]
    if stage in ("render_features", "goal_features"):
        return matcher == "disk_lightglue"
    if stage == "match_goals":
        return matcher == "disk_lightglue"
    if stage == "navigate":
        return c["navigation"]["verify"]["enabled"] and matcher == "disk_lightglue"
    return True


def gpu_count(stage):
    """The ``gpu`` resource of a stage's jobs (a function of the job's ``{variant}`` wildcard)."""
    return lambda wildcards: int(stage_uses_gpu(stage, getattr(wildcards, "variant", cfg.BASE_VARIANT)))
