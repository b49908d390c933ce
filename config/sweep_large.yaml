# Issue 17's robustness sweep: ten larger floors (5-8 rooms, 110-190 m^2 drawn) through the real
# world, exploration, coverage and mapping stages, in a working directory of its own (this overlay
# changes world.scene, so it must not share results/ with the default world):
#
#   snakemake --cores 2 --snakefile Snakefile -d ../gaussnav_sweep --configfile config/sweep_large.yaml \
#       -- results/sweep/tables/scene_quality.csv   # coverage, held-out PSNR and seconds per scene
world:
  splits:
    sweep:
      scenes: 10
      episodes_per_scene: 1   # exploration starts at the first episode's start
  scene:
    area_m2: [110.0, 190.0]
    navigable_m2: [50.0, 200.0]
    rooms: [5, 8]
  episodes:                   # only the start matters here; fewer image goals keep the world stage short
    image_goals_per_object: 1
    image_goal_candidates: 60
