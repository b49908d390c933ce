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
instances: {eps: 0.2, min_samples: 10, merge_gap: 0.0}   # the tiny map is fitted at downsample 8: sparse Gaussians, one coarse DBSCAN
classifier:                  # a few views and epochs: the tiny train split has one scene
  data: {views_per_category: 12, max_views_per_object: 6, image_size: 64}
  model: {input_size: 32}
  train: {epochs: 2, images_per_epoch: 96, batch_size: 16, patience: 1, holdout_views_per_object: 4}
matching: {features: {disk: {max_keypoints: 512}, goal_max_side: 256}}
