# GaussNav (Gaussian Splatting for Visual Navigation) for Instance ImageGoal Navigation.
# Stages: world -> (explore -> observations HDF5 -> Semantic Gaussian checkpoints -> instance renders
# -> match tables -> navigation episodes -> metrics). See README.md for the results/ layout.
import os

from snakemake.utils import min_version, validate

min_version("9.0")


configfile: os.path.join(workflow.basedir, "config", "config.yaml")


# Our validator first: it fills defaults, checks every variant and names the offending key.
from steps import config as cfg

cfg.validate(config, source="Snakemake config")
validate(config, os.path.join(workflow.basedir, "config", "schemas", "config.schema.yaml"))


include: "rules/common.smk"
include: "rules/world.smk"
include: "rules/explore.smk"
include: "rules/map.smk"


rule all:
    input:
        get_final_targets,
    default_target: True
