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
