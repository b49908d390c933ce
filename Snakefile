# GaussNav (Gaussian Splatting for Visual Navigation) for Instance ImageGoal Navigation.
# Stages: world -> (explore -> observations HDF5 -> Semantic Gaussian checkpoints -> instance renders
# -> match tables -> navigation episodes -> metrics). See README.md for the results/ layout.
import os

from snakemake.utils import min_version

min_version("9.0")


configfile: os.path.join(workflow.basedir, "config", "config.yaml")


# Validated once, here: the schema fills every default, checks every variant and names the
# offending key. Jobs receive only the keys they read (steps/stages.py).
from steps import config as cfg
from steps.raster import configure_threads_env

cfg.validate(config, source="Snakemake config")
# Jobs inherit the environment: OpenMP threads of torch and Numba wait passively on 2 cores (set
# before any job imports torch; an environment that says otherwise wins).
configure_threads_env()


# Light aggregation and bookkeeping rules run in the Snakemake process itself, also under a cluster
# executor (config/profiles/slurm): a batch job each would cost more than their work.
localrules:
    all,
    world,
    world_index,
    world_dataset_config,
    floor_episodes,
    episodes_index,
    metrics,
    variant_metrics,
    tables,
    scene_quality,
    classifier_report,
    report,


include: "rules/common.smk"
include: "rules/world.smk"
include: "rules/episodes.smk"
include: "rules/explore.smk"
include: "rules/mapping.smk"
include: "rules/instances.smk"
include: "rules/goals.smk"
include: "rules/classifier.smk"
include: "rules/renders.smk"
include: "rules/matching.smk"
include: "rules/grounding.smk"
include: "rules/navigation.smk"
include: "rules/metrics.smk"


rule all:
    input:
        get_final_targets,
    default_target: True
