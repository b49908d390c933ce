# A Snakemake 9 profile for a SLURM cluster, through snakemake-executor-plugin-slurm (a project
# dependency). Every job but the light aggregation rules (the Snakefile's `localrules`) is one sbatch
# job sized by the rule's own portable resources (threads, mem_mb, runtime in minutes, gpu: see
# rules/common.smk, `job_resources`), which scale memory with the attempt: a job killed for memory
# is resubmitted (`retries`) with twice, then three times, its mem_mb.
#
#   snakemake --profile config/profiles/slurm --configfile config/hm3d.yaml
#
# Account and partition are the cluster's: write them into `default-resources` below (or pass
# `--default-resources slurm_account=... slurm_partition=...`, which replaces this list, so repeat
# its other entries). Left out, sbatch uses your default account and the cluster's default partition.
# GPU jobs (gpu=1: Gaussian construction, instance renders, DISK/LightGlue matching, and every
# habitat-sim job) ask sbatch for `--gpus=1`; if GPUs live in their own partition, name it per rule
# in `set-resources` (commented example below).
executor: slurm
jobs: 200                  # jobs queued or running at once
retries: 2                 # attempts 2 and 3 get 2x and 3x mem_mb
latency-wait: 60           # s to wait for outputs on a shared file system
rerun-incomplete: true
printshellcmds: true
default-resources:
  mem_mb: 2000 * attempt   # rules without their own mem_mb
  runtime: 60              # minutes
  # slurm_account: my_account
  # slurm_partition: cpu
set-resources:             # cluster-specific overrides per rule (the rules' values are the defaults)
  mapping:
    runtime: 240           # an HM3D floor: thousands of frames
  # mapping:
  #   slurm_partition: gpu
  # render_instances:
  #   slurm_partition: gpu
