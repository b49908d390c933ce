# A larger evaluation: 15 val scenes x 20 episodes = 300 episodes, so that a success rate near 0.7
# has a 95% interval of about +-0.05 (60 episodes: +-0.11) and close variants can be told apart.
# The first three scenes and their episodes are those of the default val split (same indices, same
# episode count), so their cached artifacts are reused:
#
#   snakemake --cores 2 --configfile config/val_large.yaml -- results/val/metrics.csv
#   snakemake --cores 2 --configfile config/val_large.yaml -- results/val/tables/ablations.csv
world:
  splits:
    val:
      scenes: 15
      episodes_per_scene: 20
