# A Snakemake 9 profile for one workstation: the local executor with this machine's cores, memory and
# GPUs as global limits. The rules' own resources (threads, mem_mb, runtime, gpu; rules/common.smk)
# are scheduled against them: at most `gpu` jobs that may use CUDA run at once.
#
#   snakemake --profile config/profiles/local                  # the embedded default
#   snakemake --profile config/profiles/local --configfile config/hm3d.yaml
#
# Edit the three numbers for your machine. With no GPU set `gpu: 0` and every `device:` key of the
# config (mapping, renders, matching, mapping.segmentation.maskrcnn, classifier.train) to cpu: a job
# asking for a GPU cannot start where none is offered.
cores: 8
resources:
  mem_mb: 32000            # MB of RAM the jobs may claim together
  gpu: 1                   # GPUs
retries: 1                 # a job that fails is tried once more, with twice its mem_mb
printshellcmds: true
rerun-incomplete: true
