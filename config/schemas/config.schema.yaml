$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  Configuration of the GaussNav pipeline. Every key is typed and bounded; unknown keys are rejected;
  defaults are filled for omitted keys. Units are metres, degrees and pixels unless stated.
type: object
additionalProperties: false
definitions:
  range_number:
    type: array
    items: {type: number}
    minItems: 2
    maxItems: 2
  range_integer:
    type: array
    items: {type: integer, minimum: 0}
    minItems: 2
    maxItems: 2
  split:
    type: object
    additionalProperties: false
    properties:
      scenes: {type: integer, minimum: 1, maximum: 1000, description: number of scenes}
      episodes_per_scene: {type: integer, minimum: 1, maximum: 10000}
    required: [scenes, episodes_per_scene]
properties:
  seed: {type: integer, minimum: 0, default: 0, description: master seed}
  world:
    type: object
    additionalProperties: false
    default: {}
    properties:
      scene_dataset: {type: string, pattern: "^[A-Za-z0-9_]+$", default: synthetic_v1}
      splits:
        type: object
        propertyNames: {pattern: "^[a-z][a-z0-9_]*$"}
        additionalProperties: {$ref: "#/definitions/split"}
        default:
          train: {scenes: 6, episodes_per_scene: 30}
          val: {scenes: 3, episodes_per_scene: 20}
      scene:
        type: object
        additionalProperties: false
        default: {}
        properties:
          area_m2: {$ref: "#/definitions/range_number", default: [60.0, 170.0], description: floor area drawn per scene (m^2)}
          navigable_m2: {$ref: "#/definitions/range_number", default: [40.0, 150.0], description: accepted navigable area (m^2)}
          rooms: {$ref: "#/definitions/range_integer", default: [4, 7]}
          wall_height: {type: number, minimum: 2.0, maximum: 4.0, default: 2.6}
          door_width: {type: number, minimum: 0.8, maximum: 2.0, default: 1.0}
          chairs_per_dining_table: {$ref: "#/definitions/range_integer", default: [4, 6]}
          clearance: {type: number, minimum: 0.0, maximum: 1.5, default: 0.45}
          copy_share: {type: number, minimum: 0.0, maximum: 1.0, default: 0.35, description: "probability that a piece outside a set is an exact copy (mesh and texture) of an earlier one of its kind"}
          extra_furniture_per_m2: {type: number, minimum: 0.0, maximum: 1.0, default: 0.1, description: pieces beyond a room's basics per m^2 of its floor}
          clutter_per_m2: {type: number, minimum: 0.0, maximum: 5.0, default: 1.0, description: "small annotated objects (on tops and the floor) per m^2 of floor"}
          key_piece_attempts: {type: integer, minimum: 1, maximum: 10000, default: 100, description: "random poses tried for a room's key piece (bed, toilet, sofa, TV) before a systematic sweep"}
          second_bathroom_probability: {type: number, minimum: 0.0, maximum: 1.0, default: 0.6, description: "floors of 5+ rooms: the second smallest room is a bathroom"}
      navgrid:
        type: object
        additionalProperties: false
        default: {}
        properties:
          cell: {type: number, exclusiveMinimum: 0.0, maximum: 0.05, default: 0.05, description: m; at most 5 cm}
          obstacle_min_height: {type: number, minimum: 0.0, maximum: 0.5, default: 0.05}
      episodes:
        type: object
        additionalProperties: false
        default: {}
        properties:
          image_goals_per_object: {type: integer, minimum: 1, maximum: 200, default: 12}
          image_goal_candidates: {type: integer, minimum: 1, maximum: 2000, default: 300}
          image_size: {type: integer, minimum: 64, maximum: 2048, default: 512}
          hfov_range: {$ref: "#/definitions/range_integer", default: [60, 120]}
          camera_height_range: {$ref: "#/definitions/range_number", default: [0.8, 1.5]}
          camera_distance_range: {$ref: "#/definitions/range_number", default: [0.5, 2.0], description: "m from the object centre in the floor plane"}
          camera_distance_step: {type: number, minimum: 0.0, maximum: 2.0, default: 0.5, description: "m between the radii drawn (habitat's 0.5, 1.0, 1.5, 2.0); 0 = any distance"}
          look_at_jitter: {type: number, minimum: 0.0, maximum: 1.0, default: 1.0, description: "share of the half field of view the aim may be off the object centre (uniform, yaw and pitch); 0 = centred as in habitat's generator"}
          yaw_jitter_deg: {type: number, minimum: 0.0, maximum: 45.0, default: 5.0}
          pitch_jitter_deg: {type: number, minimum: 0.0, maximum: 45.0, default: 5.0}
          min_object_coverage: {type: number, minimum: 0.0, maximum: 1.0, default: 0.7}
          max_object_coverage: {type: number, minimum: 0.0, maximum: 1.0, default: 0.95, description: "views showing more of the object are not kept (the real IIN data has none above 0.94; our clean meshes read 1.0 for every unoccluded, uncropped view)"}
          frame_coverage_base: {type: number, minimum: 0.0, maximum: 1.0, default: 0.02}
          frame_coverage_slope: {type: number, minimum: 0.0, maximum: 1.0, default: 0.0232}
          view_point_spacing: {type: number, exclusiveMinimum: 0.0, maximum: 1.0, default: 0.1}
          view_point_radius: {type: number, exclusiveMinimum: 0.0, maximum: 3.0, default: 1.0}
          view_point_iou_size: {type: integer, minimum: 16, maximum: 512, default: 64}
          geodesic_range: {$ref: "#/definitions/range_number", default: [1.0, 30.0]}
          min_geodesic_ratio: {type: number, minimum: 1.0, maximum: 10.0, default: 1.05}
          goal_draw: {enum: [instance, category], default: instance, description: "instance: a goal uniformly (episodes per category follow its instances, as in the real data); category: a category uniformly, then a goal"}
      stats:
        type: object
        additionalProperties: false
        default: {}
        properties:
          reference:
            description: "real episode datasets (habitat's layout: EPISODES/SPLIT/SPLIT.json.gz and content/) measured beside our splits in world_stats.csv"
            type: array
            default: []
            items:
              type: object
              additionalProperties: false
              required: [label, episodes, split]
              properties:
                label: {type: string, pattern: "^[A-Za-z0-9 _.()-]+$"}
                episodes: {type: string, minLength: 1}
                split: {type: string, pattern: "^[A-Za-z0-9_]+$"}
  agent:
    type: object
    additionalProperties: false
    default: {}
    properties:
      radius: {type: number, exclusiveMinimum: 0.0, maximum: 1.0, default: 0.17}
      height: {type: number, exclusiveMinimum: 0.0, maximum: 3.0, default: 1.41}
      sensor_height: {type: number, exclusiveMinimum: 0.0, maximum: 3.0, default: 1.31}
  simulator:
    type: object
    additionalProperties: false
    default: {}
    properties:
      backend: {enum: [builtin, habitat_sim], default: builtin}
      turn_angle: {type: number, exclusiveMinimum: 0, maximum: 180, default: 30.0, description: deg}
      forward_step: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.25, description: m}
      allow_sliding: {type: boolean, default: false}
      success_distance: {type: number, exclusiveMinimum: 0, maximum: 5, default: 0.1, description: m}
      max_steps: {type: integer, minimum: 1, maximum: 100000, default: 1000}
      collision_substep: {type: number, exclusiveMinimum: 0, maximum: 0.25, default: 0.01, description: m}
      sensor:
        type: object
        additionalProperties: false
        default: {}
        properties:
          width: {type: integer, minimum: 8, maximum: 4096, default: 480}
          height: {type: integer, minimum: 8, maximum: 4096, default: 640}
          hfov: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 180, default: 42.0}
          depth_hfov:
            type: number
            exclusiveMinimum: 0
            exclusiveMaximum: 180
            description: >-
              deg, habitat_sim only: the depth camera's own HFOV where it differs from `hfov` (the IIN v3
              benchmark's 58); its image is resampled onto the RGB camera (steps.sim.habitat.align_depth)
              before anything reads it. Absent (no default, so that the embedded default's job configs are
              unchanged) = `hfov`: aligned RGB-D.
          min_depth: {type: number, minimum: 0, default: 0.5}
          max_depth: {type: number, exclusiveMinimum: 0, default: 5.0}
      habitat:
        type: object
        additionalProperties: false
        default: {}
        properties:
          scenes_dir: {type: string, default: data/scene_datasets}
          scene_dataset_config: {type: string, default: ""}
          gpu_device_id: {type: integer, minimum: 0, default: 0}
          recompute_navmesh: {type: boolean, default: false}
  explore:
    type: object
    additionalProperties: false
    default: {}
    properties:
      max_steps: {type: integer, minimum: 1, maximum: 100000, default: 1500}
      map_cell: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.05}
      map_size: {type: number, exclusiveMinimum: 1, maximum: 500, default: 40.0}
      obstacle_band: {$ref: "#/definitions/range_number", default: [0.35, 0.85]}
      pixel_stride: {type: integer, minimum: 1, maximum: 64, default: 4}
      obstacle_margin: {type: number, minimum: 0, maximum: 1, default: 0.05}
      min_frontier_cells: {type: integer, minimum: 1, default: 6}
      goal_reached: {type: number, exclusiveMinimum: 0, default: 0.35}
      waypoint_cells: {type: integer, minimum: 1, maximum: 50, default: 5}
      stuck_steps: {type: integer, minimum: 1, default: 12}
      blacklist_radius: {type: number, minimum: 0, default: 0.6}
      initial_spin: {type: boolean, default: true}
      escape:
        enum: [backtrack, retrace]
        default: retrace
        description: >-
          how an agent stuck in a pocket backs out: retrace steps back through the positions it passed
          (loops cut out) to the newest one 0.75 m away; backtrack plans on its map to the point
          0.75 m of travelled path back (bench/sweep_coverage.py --escape)
      keep:
        type: object
        additionalProperties: false
        default: {}
        properties:
          mode: {enum: [every, every_k, pose_change], default: pose_change}
          every_k: {type: integer, minimum: 1, default: 1}
          min_translation: {type: number, minimum: 0, default: 0.4}
          min_rotation: {type: number, minimum: 0, default: 50.0}
          min_new_area: {type: number, minimum: 0, default: 0.0}
      compression_level: {type: integer, minimum: 0, maximum: 9, default: 4}
  mapping:
    type: object
    additionalProperties: false
    default: {}
    description: Semantic Gaussian construction (docs/mapping.md)
    properties:
      downsample: {type: integer, minimum: 1, maximum: 64, default: 4, description: sensor pixels per mapping pixel per axis}
      keyframe_every: {type: integer, minimum: 1, default: 1}
      holdout_every: {type: integer, minimum: 0, default: 8, not: {const: 1}, description: "held-out candidates i % m == m // 2; 0 = none"}
      holdout_min_coverage: {type: number, minimum: 0, maximum: 1, default: 0.98}
      holdout_min_valid: {type: number, minimum: 0, maximum: 1, default: 0.5}
      min_valid_fraction: {type: number, minimum: 0, maximum: 1, default: 0.05}
      max_frames: {type: integer, minimum: 0, default: 0, description: "0 = all frames"}
      iterations: {type: integer, minimum: 0, default: 30}
      first_iterations: {type: integer, minimum: 0, default: 80}
      window_size: {type: integer, minimum: 1, default: 8}
      window_selection: {enum: [overlap, recent], default: overlap}
      current_frame_share: {type: number, minimum: 0, maximum: 1, default: 0.3}
      final_iterations: {type: integer, minimum: 0, default: 2000}
      semantic_every: {type: integer, minimum: 1, default: 2}
      near: {type: number, minimum: 0, default: 0.01, description: metres}
      overlap_pixels: {type: integer, minimum: 1, default: 400}
      adam_eps: {type: number, exclusiveMinimum: 0, default: 1.0e-15}
      max_loss: {type: number, exclusiveMinimum: 0, default: 50.0}
      seed: {type: integer, minimum: 0, default: 0}
      device: {enum: [auto, cpu, cuda], default: auto}
      eval_train_frames: {type: integer, minimum: 0, default: 16}
      figure_frames: {type: integer, minimum: 0, default: 4}
      loss:
        type: object
        additionalProperties: false
        default: {}
        properties:
          colour: {type: number, minimum: 0, default: 0.5}
          colour_l1_share: {type: number, minimum: 0, maximum: 1, default: 0.8}
          depth: {type: number, minimum: 0, default: 1.0}
          semantic: {type: number, minimum: 0, default: 0.05}
          colour_mask: {enum: [valid_depth, all], default: valid_depth}
      lr:
        type: object
        additionalProperties: false
        default: {}
        properties:
          means: {type: number, minimum: 0, default: 5.0e-4}
          colours: {type: number, minimum: 0, default: 2.5e-3}
          logit_opacities: {type: number, minimum: 0, default: 0.05}
          log_radii: {type: number, minimum: 0, default: 5.0e-3}
          semantic_logits: {type: number, minimum: 0, default: 0.02}
      densify:
        type: object
        additionalProperties: false
        default: {}
        properties:
          silhouette_threshold: {type: number, minimum: 0, maximum: 1, default: 0.5}
          depth_error_factor: {type: number, minimum: 0, default: 50.0}
          depth_error_cap: {type: number, exclusiveMinimum: 0, default: 0.04, description: "metres; .inf = the paper's mask"}
          pixel_stride: {type: integer, minimum: 1, maximum: 16, default: 1}
          init_opacity: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.5}
          init_label_logit: {type: number, default: 3.0}
      segmentation:
        type: object
        additionalProperties: false
        default: {}
        properties:
          source: {enum: [gt, noisy, maskrcnn], default: gt}
          seed: {type: integer, minimum: 0, default: 0}
          noise:
            type: object
            additionalProperties: false
            default: {}
            properties:
              boundary_px: {type: integer, minimum: 0, maximum: 50, default: 3}
              miss_rate: {type: number, minimum: 0, maximum: 1, default: 0.1}
              spurious_rate: {type: number, minimum: 0, default: 0.2}
              spurious_size: {$ref: "#/definitions/range_number", default: [0.05, 0.15]}
              confusion_rate: {type: number, minimum: 0, maximum: 1, default: 0.1}
          maskrcnn:
            type: object
            additionalProperties: false
            default: {}
            properties:
              weights: {type: string, default: data/weights/maskrcnn_resnet50_fpn_coco.pth}
              score_threshold: {type: number, minimum: 0, maximum: 1, default: 0.6}
              mask_threshold: {type: number, minimum: 0, maximum: 1, default: 0.5}
              min_size: {type: integer, minimum: 32, default: 480}
              max_size: {type: integer, minimum: 32, default: 640}
              device: {enum: [auto, cpu, cuda], default: auto}
  instances:
    type: object
    additionalProperties: false
    default: {}
    description: Object instances from the Semantic Gaussians and their ranked training views (docs/instances.md)
    properties:
      eps: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.15, description: "metres, DBSCAN neighbourhood radius"}
      min_samples: {type: integer, minimum: 1, default: 10, description: Gaussians within eps (itself included) for a DBSCAN core point}
      voxel_size: {type: number, minimum: 0, default: 0.02, description: "metres, voxel pooling of the centres before DBSCAN; 0 = none"}
      opacity_floor: {type: number, minimum: 0, maximum: 1, default: 0.3, description: less opaque Gaussians are not clustered}
      min_class_score: {type: number, minimum: 0, maximum: 1, default: 0.0, description: Gaussians whose label's class probability is lower are not clustered}
      min_gaussians: {type: integer, minimum: 1, default: 30, description: smaller clusters are dropped}
      min_extent: {type: number, minimum: 0, default: 0.1, description: "metres, clusters whose largest box side is shorter are dropped"}
      merge_gap: {type: number, minimum: 0, default: 0.0, description: "metres: DBSCAN clusters this near each other merge (closest first) while the union's largest horizontal box side stays within max_extent; 0 = no merging"}
      max_extent: {type: object, additionalProperties: {type: number, exclusiveMinimum: 0}, default: {}, description: "metres per category: the largest horizontal box side a merged instance may reach; a category absent has no limit"}
      split_factor: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.8, description: "a DBSCAN cluster wider than its category's max_extent is re-clustered at eps x split_factor, then x split_factor again, until it splits"}
      split_min_eps: {type: number, minimum: 0, default: 0.0, description: "metres: the smallest eps of that re-clustering; 0 = no splitting"}
      views:
        type: object
        additionalProperties: false
        default: {}
        description: ranking of the training frames that see an instance
        properties:
          max_views: {type: integer, minimum: 1, default: 3, description: views kept per instance (the paper renders 3)}
          min_pixels: {type: integer, minimum: 1, default: 400, description: sensor pixels of the instance a candidate view must show}
          stride: {type: integer, minimum: 1, maximum: 64, default: 4, description: depth sampled every stride-th sensor pixel for the mask}
          surface_radius: {type: number, exclusiveMinimum: 0, default: 0.05, description: "metres, a depth point this near a member is the instance's"}
          occlusion_tolerance: {type: number, minimum: 0, default: 0.05, description: "metres, depth slack of the occlusion test"}
          distance_range: {$ref: "#/definitions/range_number", default: [0.5, 2.0], description: "metres, camera-to-centroid distances scored 1"}
          distance_falloff: {type: number, minimum: 0, default: 1.0, description: "metres, decay of the distance factor outside the range"}
          target_coverage: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.1, description: frame share at which the area factor saturates}
      evaluation:
        type: object
        additionalProperties: false
        default: {}
        description: evaluation only, against the semantic sensor's objects (never fed back)
        properties:
          min_pixels: {type: integer, minimum: 1, default: 200, description: sensor pixels in some frame for a true object to count as seen}
          min_share: {type: number, minimum: 0, maximum: 1, default: 0.5, description: share of voting members the matched object must hold}
          merge_share: {type: number, minimum: 0, maximum: 1, default: 0.2, description: share that makes an object part of a merge}
  grounding:
    type: object
    additionalProperties: false
    default: {}
    description: The selected instance -> a 3D goal for the planner (steps/grounding, docs/grounding.md)
    properties:
      source: {enum: [match, oracle_goal], default: match, description: "match: the matcher's instance | oracle_goal: the true object's box (the gt_goal ablation)"}
      eps: {type: number, exclusiveMinimum: 0, default: 0.1, description: "metres, DBSCAN radius cleaning the selected instance's member centres"}
      min_samples: {type: integer, minimum: 1, default: 5, description: DBSCAN core-point count}
      trim_percent: {type: number, minimum: 0, maximum: 25, default: 2.0, description: percent of the kept members cut from each end of every axis for the goal box}
      candidates: {type: integer, minimum: 1, maximum: 20, default: 3, description: "the match ranking's first instances grounded per episode into goal_candidates.csv (rank 0 = goals.csv's goal): the fallbacks of a verifying agent (navigation.verify)"}
  renders:
    type: object
    additionalProperties: false
    default: {}
    description: Per-instance renders with novel view synthesis (steps/renders, docs/renders.md)
    properties:
      views_per_instance: {type: integer, minimum: 1, maximum: 20, default: 3, description: best training views rendered per instance (the paper renders 3)}
      view_source: {enum: [training, object_centred, both], default: both, description: "training: the instance's ranked training views (the paper; the training_views variant) | object_centred: cameras in observed free space aimed at the instance | both (the default: object views localize goal cameras better)"}
      width: {type: integer, minimum: 16, maximum: 4096, default: 240, description: "pixels, render width (portrait like the 480x640 sensor)"}
      height: {type: integer, minimum: 16, maximum: 4096, default: 320, description: pixels, render height}
      hfov: {type: number, minimum: 0, maximum: 170, default: 70.0, description: "degrees, horizontal field of view of every render (70: nearer the goal images' 60-120 than the sensor's 42; docs/renders.md); 0 = the observation store's (the sensor_renders variant)"}
      object_min_weight: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5, description: "a pixel is the instance's when its members' composited weight is at least this"}
      gt_renders: {type: boolean, default: false, description: colour from the simulator's renderer at the same poses (oracle ablation of the paper's NVS table)}
      device: {enum: [auto, cpu, cuda], default: auto}
      nvs:
        type: object
        additionalProperties: false
        default: {}
        description: novel view synthesis about the object centre (the paper's c2w_h, c2w_v)
        properties:
          n_v: {enum: [1, 3, 5], default: 3, description: "renders per base view and direction, the base included: 1 = no NVS, 3 = +-step, 5 = +-step, +-2 step"}
          step_deg: {type: number, exclusiveMinimum: 0, maximum: 90, default: 15, description: degrees between novel views (the paper 15)}
          direction: {enum: [horizontal, vertical, both], default: vertical, description: "horizontal: R_y (orbit about up) | vertical: R_x | both: 1 + 2 (n_v - 1) renders per base view"}
          object_frame: {enum: [paper, level], default: paper, description: "paper: forward exact, up re-orthogonalised | level: up = world +y exact (horizontal NVS keeps the camera height)"}
          drop_blocked: {type: boolean, default: false, description: "drop novel views whose camera centre is not in free space (free_space); the paper keeps them all"}
      free_space:
        type: object
        additionalProperties: false
        default: {}
        description: when a camera centre stands in explored free space (novel views' camera_free flag, object-centred candidates)
        properties:
          clearance: {type: number, minimum: 0, default: 0.1, description: "metres from the camera centre to the nearest opaque Gaussian"}
          opacity_floor: {type: number, minimum: 0, maximum: 1, default: 0.3, description: Gaussians at least this opaque count for the clearance}
          free_margin: {type: number, minimum: 0, default: 0.1, description: "metres: observed free when this much nearer than the sensor depth"}
          min_free_frames: {type: integer, minimum: 1, default: 1, description: frames that must observe the camera centre as free}
      object_views:
        type: object
        additionalProperties: false
        default: {}
        description: object-centred base views (view_source object_centred or both)
        properties:
          count: {type: integer, minimum: 1, maximum: 32, default: 4, description: object-centred base views kept per instance}
          heights: {type: array, items: {type: number, minimum: 0.1, maximum: 3}, minItems: 1, default: [0.9, 1.3], description: "metres above the floor of the candidate cameras (goal images 0.8-1.5)"}
          distances: {type: array, items: {type: number, exclusiveMinimum: 0, maximum: 5}, minItems: 1, default: [1.0, 1.5, 2.0], description: "metres, horizontal distance camera -> instance centre (goal images 0.5-2)"}
          azimuth_step: {type: number, minimum: 1, maximum: 180, default: 30, description: degrees between candidate azimuths}
          min_separation: {type: number, minimum: 0, maximum: 180, default: 60, description: degrees of azimuth between two kept views}
          score_width: {type: integer, minimum: 8, maximum: 640, default: 60, description: "pixels, width of the low-resolution scoring render"}
          min_visible: {type: number, minimum: 0, maximum: 1, default: 0.5, description: candidates whose instance is less unoccluded are dropped}
          target_coverage: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.1, description: image share at which the score's area factor saturates}
  classifier:
    type: object
    additionalProperties: false
    default: {}
    description: The goal-image classifier, trained on goal-like views of the train split (steps/classifier, docs/classifier.md)
    properties:
      predict:
        type: object
        additionalProperties: false
        default: {}
        description: how classify_goals turns the network's output into probabilities
        properties:
          prior: {enum: [objects, uniform], default: objects, description: "objects: weight the class-balanced output by the training objects' category shares (the train split's goal prior, Bayes' rule); uniform: the output as it is"}
      data:
        type: object
        additionalProperties: false
        default: {}
        description: goal-like training views per train scene (python -m steps.world goal-views), by the episode generator's rules
        properties:
          views_per_category: {type: integer, minimum: 1, maximum: 100000, default: 160, description: views per goal category and scene, split evenly over the category's objects in the scene}
          max_views_per_object: {type: integer, minimum: 1, maximum: 100000, default: 80, description: cap of views per object}
          candidates_per_view: {type: integer, minimum: 1, maximum: 1000, default: 10, description: candidate cameras tried per wanted view before an object gives up}
          image_size: {type: integer, minimum: 16, maximum: 1024, default: 128, description: "pixels, side of the stored square views; coverage is judged at this size"}
          supersample: {type: integer, minimum: 1, maximum: 8, default: 2, description: the kept view is rendered at image_size x supersample and area-averaged down}
          retexture_share: {type: number, minimum: 0, maximum: 1, default: 0.0, description: "share of each object's views rendered (same cameras) in a copy of the scene whose every surface has a random texture; 0 = none"}
          retexture_sets: {type: integer, minimum: 1, maximum: 32, default: 3, description: retextured copies per scene; views cycle through them}
          seed: {type: integer, minimum: 0, default: 0, description: added to the master seed}
      model:
        type: object
        additionalProperties: false
        default: {}
        properties:
          arch: {enum: [resnet18, resnet34, resnet50], default: resnet18, description: torchvision architecture (the paper fine-tunes a ResNet-50)}
          input_size: {type: integer, minimum: 32, maximum: 512, default: 64, description: "pixels, side of the square network input"}
          weights: {type: string, default: "", description: "'' = from scratch; else the path of a local torchvision ImageNet state dict for arch (never downloaded; a missing file is an error)"}
      train:
        type: object
        additionalProperties: false
        default: {}
        properties:
          epochs: {type: integer, minimum: 1, maximum: 1000, default: 10}
          images_per_epoch: {type: integer, minimum: 6, maximum: 10000000, default: 2400, description: "training images per epoch, the same number per category (whole passes over a category's views in random order, then part of one more)"}
          batch_size: {type: integer, minimum: 2, maximum: 4096, default: 32}
          lr: {type: number, exclusiveMinimum: 0, maximum: 1, default: 2.0e-3, description: "AdamW learning rate, cosine decay to 0 over all steps"}
          weight_decay: {type: number, minimum: 0, maximum: 1, default: 5.0e-4}
          label_smoothing: {type: number, minimum: 0, maximum: 0.5, default: 0.1}
          holdout_share: {type: number, minimum: 0, maximum: 0.5, default: 0.2, description: "share of each category's objects held out (whole objects) for early stopping; a category with 2+ objects holds out at least one, one with a single object none"}
          holdout_views_per_object: {type: integer, minimum: 1, maximum: 100000, default: 16, description: views of each held-out object that are scored}
          patience: {type: integer, minimum: 1, maximum: 1000, default: 5, description: epochs without a better held-out balanced accuracy before training stops (small held-out sets are noisy)}
          seed: {type: integer, minimum: 0, default: 0, description: added to the master seed}
          device: {enum: [auto, cpu, cuda], default: cpu, description: "the classifier's device, for training and for predicting the goal images (classify_goals); cpu keeps runs bit-reproducible across machines; auto = cuda when present"}
      augment:
        type: object
        additionalProperties: false
        default: {}
        description: per training image, drawn from the training seed
        properties:
          crop_scale: {$ref: "#/definitions/range_number", default: [0.55, 1.0], description: area share of the random resized crop}
          crop_ratio: {$ref: "#/definitions/range_number", default: [0.8, 1.25], description: aspect-ratio range of the crop (log-uniform)}
          flip: {type: boolean, default: true, description: horizontal flip with probability 0.5}
          brightness: {type: number, minimum: 0, maximum: 1, default: 0.3, description: "factor drawn from [1 - b, 1 + b]"}
          contrast: {type: number, minimum: 0, maximum: 1, default: 0.3}
          saturation: {type: number, minimum: 0, maximum: 1, default: 0.4}
          hue: {type: number, minimum: 0, maximum: 0.5, default: 0.08, description: "hue shift drawn from [-h, h], in turns"}
          grayscale_probability: {type: number, minimum: 0, maximum: 1, default: 0.05}
          blur_probability: {type: number, minimum: 0, maximum: 1, default: 0.3}
          blur_sigma: {$ref: "#/definitions/range_number", default: [0.3, 1.2], description: "pixels at the network input, Gaussian blur sigma range"}
  matching:
    type: object
    additionalProperties: false
    default: {}
    description: Goal image vs per-instance renders, DISK + LightGlue match tables and i_max (steps/matching, docs/matching.md)
    properties:
      matcher: {enum: [disk_lightglue, sift, random, oracle], default: disk_lightglue, description: "disk_lightglue (the paper) | sift (OpenCV SIFT + ratio test) | random (seeded candidate) | oracle (the true instance; evaluation only)"}
      features:
        type: object
        additionalProperties: false
        default: {}
        description: feature extraction, once per render and once per goal image
        properties:
          disk:
            type: object
            additionalProperties: false
            default: {}
            properties:
              max_keypoints: {type: integer, minimum: 1, maximum: 16384, default: 2048, description: keypoints per image (the paper 2048)}
              window_size: {type: integer, minimum: 1, maximum: 31, default: 5, description: "pixels, heatmap non-maximum suppression window"}
              score_threshold: {type: number, default: 0.0, description: heatmap values at or below this are no keypoint}
          sift:
            type: object
            additionalProperties: false
            default: {}
            properties:
              max_keypoints: {type: integer, minimum: 0, maximum: 16384, default: 2048, description: "OpenCV nfeatures (0 = all)"}
              contrast_threshold: {type: number, exclusiveMinimum: 0, default: 0.04, description: OpenCV contrastThreshold}
              edge_threshold: {type: number, exclusiveMinimum: 0, default: 10.0, description: OpenCV edgeThreshold}
              sigma: {type: number, exclusiveMinimum: 0, default: 1.6, description: "pixels, OpenCV sigma"}
          render_max_side: {type: integer, minimum: 0, maximum: 8192, default: 0, description: "pixels, renders with a longer side are shrunk to it before extraction; 0 = as stored"}
          goal_max_side: {type: integer, minimum: 0, maximum: 8192, default: 256, description: "pixels, likewise for the goal images (stored 512 x 512)"}
          descriptor_dtype: {enum: [float16, float32], default: float16, description: descriptor storage in the feature store}
      first_pass:
        type: object
        additionalProperties: false
        default: {}
        description: cheap ranking of every candidate render on the cached descriptors
        properties:
          ratio: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.95, description: "nearest / second-nearest distance below this (1 = no ratio test)"}
          mutual: {type: boolean, default: true, description: mutual nearest neighbours only}
          geometric_top: {type: integer, minimum: 0, default: 0, description: "the renders with the most first-pass matches, this many, are re-ranked by the RANSAC fundamental-matrix inliers of those matches (OpenCV MAGSAC) before re-scoring; 0 = by the count alone"}
          geometric_threshold: {type: number, exclusiveMinimum: 0, default: 3.0, description: "px of the feature images, MAGSAC's inlier threshold for geometric_top"}
          geometric_iters: {type: integer, minimum: 1, default: 500, description: "MAGSAC iterations at most for geometric_top"}
      rescore:
        type: object
        additionalProperties: false
        default: {}
        description: the renders the full matcher re-scores
        properties:
          top_k: {type: integer, minimum: 0, default: 4, description: "renders re-scored, best first pass first; 0 = all (the paper's exhaustive matching)"}
          max_per_instance: {type: integer, minimum: 0, default: 1, description: "at most this many per instance; 0 = no limit"}
          escalate_top_k: {type: integer, minimum: 0, default: 0, description: "when the goal-camera localization is unsure, re-score up to this many renders in all and localize again; 0, or not above top_k (or top_k 0 = all), never"}
          escalate_below: {type: number, minimum: -1, maximum: 1, default: 0.5, description: "unsure: no pose hypothesis, no candidate fitting the goal image (with the fit test), or the chosen view's colour agreement (localize.agreement_blocks) below this"}
      lightglue:
        type: object
        additionalProperties: false
        default: {}
        properties:
          depth_confidence: {type: number, minimum: -1, maximum: 1, default: 0.95, description: "adaptive depth (early stop); -1 = off"}
          width_confidence: {type: number, minimum: -1, maximum: 1, default: 0.99, description: "adaptive width (point pruning); -1 = off"}
          filter_threshold: {type: number, minimum: 0, maximum: 1, default: 0.1, description: match score threshold}
      sift_ratio: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.8, description: "Lowe's ratio of the sift matcher"}
      geometry:
        type: object
        additionalProperties: false
        default: {}
        description: RANSAC fundamental-matrix inliers of the re-scored pairs (OpenCV)
        properties:
          verify: {type: boolean, default: false, description: compute the inliers (always on with score inliers)}
          threshold: {type: number, exclusiveMinimum: 0, default: 3.0, description: "pixels of the feature images, RANSAC threshold"}
          confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.999}
          max_iters: {type: integer, minimum: 1, default: 2000}
      localize:
        type: object
        additionalProperties: false
        default: {}
        description: "beyond the paper: localize the goal camera by PnP on the re-scored renders' depth, pick the candidate centred in the map's view from there (docs/matching.md)"
        properties:
          enabled: {type: boolean, default: true, description: "select by the localized view (false: i_max by Omega alone, the paper's rule; the paper_match variant)"}
          min_inliers: {type: integer, minimum: 6, default: 12, description: "PnP RANSAC inliers a pose hypothesis needs"}
          reprojection_px: {type: number, exclusiveMinimum: 0, default: 4.0, description: "px of the goal feature image, RANSAC reprojection threshold"}
          max_iters: {type: integer, minimum: 1, default: 1000}
          confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.999}
          resolution: {type: integer, minimum: 16, default: 96, description: "px, side of the square map render from each pose hypothesis"}
          agreement_blocks: {type: integer, minimum: 1, default: 1, description: "the colour agreement of a hypothesis' render with the goal image is the mean NCC over this x this tiles of it (1 = one NCC over the whole image)"}
          centre_sigma: {type: number, exclusiveMinimum: 0, default: 0.3, description: "centre weight of the visibility: a Gaussian of this x resolution px"}
          min_visible: {type: number, minimum: 0, default: 1.0, description: "weighted pixels the best candidate needs; below, i_max by Omega decides"}
          prior_power: {type: number, minimum: 0, default: 0.0, description: "candidates rank by visibility x p(category)^this (the classifier's probability; 0 = visibility alone)"}
          min_object_coverage: {type: number, minimum: 0, maximum: 1, default: 0.6, description: "a visible candidate fits the goal image when the view from the pose shows at least this share of its unoccluded projection (IIN goal images show 0.7-0.95 of their object); the pose hypothesis with the best colour agreement among those with a fitting candidate is kept, and the candidate is chosen among the fitting ones. 0 together with min_frame_coverage 0: no fit test (every visible candidate, the best agreement)"}
          min_frame_coverage: {type: number, minimum: 0, maximum: 1, default: 0.01, description: "... and it covers at least this share of the view (IIN: more than 0.02 + 0.0232 x the object's surface area)"}
      score: {enum: [matches, inliers, object_inliers], default: inliers, description: "Omega(s): matched keypoints (the paper) | their RANSAC inliers | those inliers whose render keypoint lies on the instance (its object mask dilated by object_mask_dilate px)"}
      object_mask_dilate: {type: integer, minimum: 0, default: 4, description: "px of the renders' object masks added around the instance for score object_inliers"}
      min_score: {type: integer, minimum: 0, default: 0, description: "an episode whose best Omega is below this selects no instance (-1)"}
      candidate_fallback: {enum: [none, next_category, all], default: next_category, description: "candidates when the predicted category has no instance: none | the most probable category that has one | all instances"}
      top_categories: {type: integer, minimum: 1, maximum: 6, default: 3, description: "candidates are the instances of the classifier's k most probable categories (1 = the paper: the predicted category only; 3 recovers most of a weak classifier's errors; ignored with use_classifier false)"}
      use_classifier: {type: boolean, default: false, description: "candidates are the instances of the classifier's top_categories most probable categories (false, the default: every instance; the goal-camera localization picks among them better than the classifier restricts them)"}
      device: {enum: [auto, cpu, cuda], default: auto, description: "torch device of DISK and LightGlue (feature stores, match tables, the verifying agent); auto = cuda when present, so a CPU machine's results are unchanged; the first pass and SIFT run on the CPU"}
  navmap:
    type: object
    additionalProperties: false
    default: {}
    description: The bird's-eye navigation map from the Semantic Gaussians (steps/navmap, docs/navigation.md)
    properties:
      cell: {type: number, exclusiveMinimum: 0, maximum: 0.2, default: 0.05, description: "metres, map cell and voxel footprint"}
      voxel_height: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.05, description: "metres, vertical side of a voxel"}
      opacity_floor: {type: number, minimum: 0, maximum: 1, default: 0.3, description: less opaque Gaussians are not projected}
      min_points: {type: integer, minimum: 1, default: 1, description: Gaussians a voxel must hold to be occupied}
      obstacle_band: {$ref: "#/definitions/range_number", default: [0.1, 1.41], description: "metres above the floor: occupied voxels in it are obstacles (the agent's height)"}
      floor_band: {$ref: "#/definitions/range_number", default: [-0.1, 0.05], description: "metres about the floor: occupied voxels in it are floor evidence"}
      floor_close_radius: {type: number, minimum: 0, maximum: 20, default: 2.0, description: "cells, closing radius filling holes in the floor evidence"}
      explored_free: {type: boolean, default: true, description: also count the floor the stored depth frames saw as free}
      explored_stride: {type: integer, minimum: 1, maximum: 64, default: 8, description: depth pixels used for that carving (every k-th row and column)}
      margin: {type: number, minimum: 0, maximum: 5, default: 0.5, description: "metres of unknown border around the Gaussians' extent"}
      largest_component: {type: boolean, default: true, description: the stored navigable grid keeps only its largest connected region}
  navigation:
    type: object
    additionalProperties: false
    default: {}
    description: The GaussNav agent (steps/agents/gaussnav.py, docs/navigation.md)
    properties:
      obstacle_margin: {type: number, minimum: 0, maximum: 0.5, default: 0.05, description: "metres added to agent.radius when dilating obstacles for planning"}
      step_margin: {type: number, minimum: 0, maximum: 0.5, default: 0.02, description: "metres added to agent.radius for the forward-step collision check"}
      min_progress: {type: number, minimum: 0, maximum: 0.25, default: 0.02, description: "metres of field distance a chosen forward step must gain"}
      search_expansions: {type: integer, minimum: 0, default: 4000, description: states the fallback action search may expand}
      blocked_ahead: {$ref: "#/definitions/range_number", default: [0.2, 0.3], description: "metres ahead marked as obstacle after a blocked forward step"}
      blocked_half_width: {type: number, minimum: 0, maximum: 0.5, default: 0.1, description: "metres either side of the heading marked then"}
      max_collisions: {type: integer, minimum: 0, default: 40, description: blocked steps after which the agent calls STOP}
      face_goal: {type: boolean, default: true, description: turn to face the goal object before STOP}
      goal:
        type: object
        additionalProperties: false
        default: {}
        description: the stop region near the grounded box (steps/planning/goal.py)
        properties:
          min_distance: {type: number, minimum: 0, maximum: 2, default: 0.0, description: "metres, floor-plane distance from the box a stop cell keeps at least"}
          max_distance: {type: number, exclusiveMinimum: 0, maximum: 3, default: 0.7, description: "metres, ... and at most (view points lie within 1.0 m)"}
          min_view_share: {type: number, minimum: 0, maximum: 1, default: 0.5, description: share of the box's footprint samples a preferred stop cell sees unobstructed}
          box_pad: {type: integer, minimum: 0, maximum: 20, default: 2, description: "cells around the box whose obstacles do not block its view"}
          fallback_slack: {type: number, minimum: 0, maximum: 2, default: 0.1, description: "metres beyond the nearest reachable distance when no cell is within max_distance"}
      verify:
        type: object
        additionalProperties: false
        default: {}
        description: "beyond the paper (steps/agents/verify.py): at a stop spot, facing the candidate, match the live RGB frame with the goal image (the matching stage's extractor and matcher, RANSAC F inliers of matching.geometry); below min_inliers go on to the next instance of goal_candidates.csv"
        properties:
          enabled: {type: boolean, default: false}
          min_inliers: {type: integer, minimum: 0, default: 15, description: RANSAC inliers that accept a candidate}
          max_candidates: {type: integer, minimum: 1, maximum: 20, default: 3, description: "candidates tried at most (no more than grounding.candidates exist); the last is accepted unverified"}
          max_side: {type: integer, minimum: 0, maximum: 4096, default: 320, description: "pixels, the live frame's longer side before feature extraction (0 = as rendered)"}
  tables:
    type: object
    additionalProperties: false
    default: {}
    description: Which variants fill which of the paper's tables (python -m steps.evaluation.tables); every name must be default or a configured variant
    properties:
      reference: {type: string, default: default, description: rows are compared with this variant on the same episodes}
      main: {type: array, items: {type: string}, default: [default]}
      ablations: {type: array, items: {type: string}, default: []}
      error_analysis: {type: array, items: {type: string}, default: []}
      nvs: {type: array, items: {type: string}, default: [], description: variants of the NVS table (match success only; nothing navigates)}
      classifier:
        type: object
        additionalProperties: false
        default: {}
        properties:
          with: {type: string, default: default}
          without: {type: string, default: ""}
      instances: {type: array, items: {type: string}, default: [default], description: map variants of the instance-count table}
      labels: {type: object, additionalProperties: {type: string}, default: {}, description: "variant -> its row label (default: the variant's name)"}
  dataset:
    type: object
    additionalProperties: false
    default: {}
    description: >-
      Where the evaluated splits' IIN episodes come from: the synthetic world's (results/world/episodes, the
      embedded default) or a habitat IIN dataset folder (config/hm3d.yaml). Read by the workflow and its
      floor_episodes stage only, so the stages' job configs do not hold it.
    properties:
      episodes_dir: {type: string, default: "", description: "\"\" = the synthetic world; else a habitat dataset folder holding <split>/<split>.json.gz and <split>/content/<SceneID>.json.gz (e.g. data/datasets/instance_imagenav/hm3d/v3), relative to the working directory"}
      splits: {type: array, items: {type: string, pattern: "^[a-z][a-z0-9_]*$"}, default: [val], description: "splits read from episodes_dir (the others, such as the classifier's train split, stay synthetic)"}
      floor_gap: {type: number, exclusiveMinimum: 0, default: 1.0, description: "m; a scene's episodes whose start heights are more than this apart are on different floors: each floor is its own unit (<SceneID>_f<k>, k from the lowest) with its own exploration and map, as the public GaussNav code stores observations per floor; a one-floor scene keeps its SceneID"}
  variants:
    type: object
    default: {}
    propertyNames: {pattern: "^[a-z][a-z0-9_]*$", not: {const: default}}
    additionalProperties:
      type: object
      description: >-
        Overrides of the sections above (deep-merged over the base config). The world, the
        simulator and the exploration record are shared by all variants, so a variant may not
        override `world`, `seed`, `agent`, `simulator`, `explore` or `tables`.
      propertyNames: {not: {enum: [world, seed, agent, simulator, explore, variants, tables, dataset]}}
