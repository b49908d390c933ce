# The embedded default: GaussNav on the synthetic HM3D-like world, CPU-sized.
# Units are in the comments; config/schemas/config.schema.yaml documents and validates every key.

seed: 0                     # master seed; every stage derives its own seeds from it

world:
  scene_dataset: synthetic_v1
  splits:
    train:                  # goal images for training the goal classifier
      scenes: 6
      episodes_per_scene: 30
    val:                    # the evaluation split
      scenes: 3
      episodes_per_scene: 20
  scene:
    area_m2: [60.0, 170.0]  # floor area drawn per scene, m^2
    navigable_m2: [40.0, 150.0]  # a scene is redrawn until its navigable area is in this range, m^2
    rooms: [4, 7]
    wall_height: 2.6        # m
    door_width: 1.0         # m
    chairs_per_dining_table: [4, 6]
    clearance: 0.45         # m of free floor kept between pieces of furniture
  navgrid:
    cell: 0.05              # m
    obstacle_min_height: 0.05  # m; lower geometry (rugs) is walkable
  episodes:
    image_goals_per_object: 4
    image_goal_candidates: 100
    image_size: 512         # px, square goal images
    hfov_range: [60, 120]   # deg, integer
    camera_height_range: [0.8, 1.5]   # m above the floor
    camera_distance_range: [0.5, 2.0] # m from the object centre
    yaw_jitter_deg: 5.0
    min_object_coverage: 0.7
    frame_coverage_base: 0.02         # frame_coverage > base + slope * surface_area
    frame_coverage_slope: 0.0232
    view_point_spacing: 0.1           # m grid of view points
    view_point_radius: 1.0            # m from the object box
    view_point_iou_size: 64           # px of the small renders scoring view points
    geodesic_range: [1.0, 30.0]       # m from start to the nearest view point
    min_geodesic_ratio: 1.05

agent:
  radius: 0.17              # m
  height: 1.41              # m
  sensor_height: 1.31       # m

variants: {}                # name -> overrides of the sections above (see README, "Variants")
