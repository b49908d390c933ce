# A tiny world for tests and CI: one small scene and a handful of episodes per split.
seed: 7
world:
  splits:
    train:
      scenes: 1
      episodes_per_scene: 4
    val:
      scenes: 1
      episodes_per_scene: 5
  scene:
    area_m2: [30.0, 38.0]
    navigable_m2: [8.0, 40.0]
    rooms: [2, 3]
  episodes:
    image_goals_per_object: 2
    image_goal_candidates: 16
mapping: {downsample: 8, iterations: 20, first_iterations: 40, final_iterations: 200, holdout_min_coverage: 0.9, window_size: 5, eval_train_frames: 8, figure_frames: 2}
instances: {eps: 0.2}        # the tiny map is fitted at downsample 8: sparser Gaussians
