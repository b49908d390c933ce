# The embedded default: GaussNav on the synthetic HM3D-like world, CPU-sized.
# Units are in the comments; config/schemas/config.schema.yaml documents and validates every key.

seed: 0                     # master seed; every stage derives its own seeds from it

world:
  scene_dataset: synthetic_v1
  splits:
    train:                  # goal images for training the goal classifier
      scenes: 18              # objects for the classifier (earlier world: 18 scenes 0.79 val accuracy, 6 scenes 0.66)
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
    copy_share: 0.35        # share of pieces outside sets that are exact copies of an earlier one
    extra_furniture_per_m2: 0.1   # pieces beyond a room's basics, per m^2 of its floor
    clutter_per_m2: 1.0     # small annotated objects per m^2 of floor
    key_piece_attempts: 100 # random poses for a bed/toilet/sofa/TV before a systematic sweep
    second_bathroom_probability: 0.6  # floors of 5+ rooms
  navgrid:
    cell: 0.05              # m
    obstacle_min_height: 0.05  # m; lower geometry (rugs) is walkable
  episodes:
    image_goals_per_object: 12        # the real val_mini's median is 11
    image_goal_candidates: 300
    image_size: 512         # px, square goal images
    hfov_range: [60, 120]   # deg, integer
    camera_height_range: [0.8, 1.5]   # m above the floor
    camera_distance_range: [0.5, 2.0] # m from the object centre, in the floor plane
    camera_distance_step: 0.5         # m between radii (habitat's 0.5, 1.0, 1.5, 2.0); 0 = any
    look_at_jitter: 1.0               # aim up to this share of the half FOV off the object centre
    yaw_jitter_deg: 5.0
    pitch_jitter_deg: 5.0
    min_object_coverage: 0.7
    max_object_coverage: 0.95         # fully visible views are not kept (the real data has none above 0.94)
    frame_coverage_base: 0.02         # frame_coverage > base + slope * surface_area
    frame_coverage_slope: 0.0232
    view_point_spacing: 0.1           # m grid of view points
    view_point_radius: 1.0            # m from the object box
    view_point_iou_size: 64           # px of the small renders scoring view points
    geodesic_range: [1.0, 30.0]       # m from start to the nearest view point
    min_geodesic_ratio: 1.05
    goal_draw: instance               # a goal uniformly (or: category, then a goal)
  stats:                    # results/world/tables/world_stats.csv: our splits beside real IIN datasets
    reference:              # measured by the same code (episode files only); paths from the repository root
      - {label: real IIN v3 val_mini, episodes: data/reference/iin_hm3d_v3_val_mini, split: val_mini}

agent:
  radius: 0.17              # m
  height: 1.41              # m
  sensor_height: 1.31       # m

simulator:
  backend: builtin          # builtin (the synthetic world) | habitat_sim (HM3D, docs/habitat.md)
  turn_angle: 30.0          # deg per turn_left / turn_right (IIN benchmark; the paper's text says 25)
  forward_step: 0.25        # m per move_forward
  allow_sliding: false      # habitat's allow_sliding: slide along obstacles instead of stopping
  success_distance: 0.1     # m; success = STOP with distance_to_goal (nearest view point) below this
  max_steps: 1000           # actions per episode, STOP included
  collision_substep: 0.01   # m; the built-in backend checks move_forward every this far
  sensor:                   # the agent's RGB-D + semantic camera at agent.sensor_height (IIN v3 Stretch)
    width: 480              # px
    height: 640             # px
    hfov: 42.0              # deg, horizontal
    min_depth: 0.5          # m; depth is clipped to [min_depth, max_depth] as habitat-lab does
    max_depth: 5.0          # m
  habitat:                  # read only by backend: habitat_sim
    scenes_dir: data/scene_datasets  # the episodes' scene_id is relative to this
    scene_dataset_config: ""         # "" = each episode's own scene_dataset_config
    gpu_device_id: 0
    recompute_navmesh: false         # rebuild the navmesh for agent.radius / agent.height at load

explore:                    # frontier exploration in the first episode of each scene
  max_steps: 1500           # actions
  map_cell: 0.05            # m, the agent's exploration / obstacle maps
  map_size: 40.0            # m, side of the map around the start
  obstacle_band: [0.35, 0.85]  # m above the floor: depth points in it are obstacles
  pixel_stride: 4           # depth pixels used for mapping: every k-th row and column
  obstacle_margin: 0.05     # m added to agent.radius when planning
  min_frontier_cells: 6
  goal_reached: 0.35        # m
  waypoint_cells: 5         # cells, ring of the short-term goal
  stuck_steps: 12
  blacklist_radius: 0.6     # m
  initial_spin: true
  escape: retrace           # retrace | backtrack: how a stuck agent backs out (README, "Frontier exploration")
  keep:                     # which frames go to the observation store
    mode: pose_change       # every | every_k | pose_change
    every_k: 1              # with mode every_k
    min_translation: 0.4    # m, with mode pose_change
    min_rotation: 50.0      # deg, with mode pose_change
    min_new_area: 1.0       # m^2, with mode pose_change: a frame seeing this much floor no kept frame saw is kept too
  compression_level: 4      # gzip level of the HDF5 datasets

mapping:                    # Semantic Gaussian construction (docs/mapping.md); CPU-sized defaults
  downsample: 4             # sensor pixels per mapping pixel per axis: 480x640 -> 120x160 (fit and evaluation)
  keyframe_every: 1         # every k-th training frame is a keyframe
  holdout_every: 8          # held-out candidates: frames with i % 8 == 4 (0 = none)
  holdout_min_coverage: 0.98  # ... held out only if training frames see this share of their valid pixels
  holdout_min_valid: 0.5    # ... and this share of their pixels has valid depth
  min_valid_fraction: 0.05  # frames with less valid depth are not fitted
  max_frames: 0             # use only the first n frames (0 = all)
  iterations: 30            # update steps per keyframe
  first_iterations: 80      # update steps after the first keyframe
  window_size: 8            # keyframes an update samples from (the current one included)
  window_selection: overlap # overlap (SplaTAM's co-visibility) | recent
  current_frame_share: 0.3  # share of the update steps on the current keyframe
  final_iterations: 2000    # refinement steps over all keyframes at the end
  semantic_every: 2         # the semantic term enters every k-th step
  near: 0.01                # m, rasterizer near plane
  overlap_pixels: 400       # pixels sampled to score keyframe co-visibility
  adam_eps: 1.0e-15
  max_loss: 50.0            # a non-finite loss or one above this stops the stage (nothing written)
  seed: 0                   # added to the master seed
  device: auto              # auto (cuda when present) | cpu | cuda
  eval_train_frames: 16     # training frames re-rendered for the quality table's train rows
  figure_frames: 4          # held-out frames in the quality PNG
  loss:
    colour: 0.5             # weight of 0.8 L1 + 0.2 (1 - SSIM)
    colour_l1_share: 0.8
    depth: 1.0              # weight of the depth L1 (m) over valid depth
    semantic: 0.05          # weight of the semantic cross-entropy
    colour_mask: valid_depth  # valid_depth | all
  lr:                       # Adam learning rates per unit of the stored parameter
    means: 5.0e-4           # m (5x SplaTAM's 1e-4: 30 steps per keyframe on the CPU)
    colours: 2.5e-3
    logit_opacities: 0.05
    log_radii: 5.0e-3       # (5x SplaTAM's 1e-3)
    semantic_logits: 0.02
  densify:
    silhouette_threshold: 0.5
    depth_error_factor: 50.0  # x the median depth error
    depth_error_cap: 0.04   # m, cap of that threshold (a deviation from the paper; .inf = the paper's mask)
    pixel_stride: 1         # one Gaussian per stride x stride block of mask pixels
    init_opacity: 0.5
    init_label_logit: 3.0   # logit of the segmented class (others 0)
  segmentation:
    source: gt              # gt (semantic sensor) | noisy (seeded noise model) | maskrcnn (torchvision, local weights)
    seed: 0                 # added to the master seed (noisy)
    noise:
      boundary_px: 3        # max erosion / dilation per instance, sensor pixels
      miss_rate: 0.1        # instance dropped to background
      spurious_rate: 0.2    # mean spurious blobs per frame (Poisson)
      spurious_size: [0.05, 0.15]  # blob semi-axes, fraction of the shorter image side
      confusion_rate: 0.1   # instance relabelled to another goal class
    maskrcnn:
      weights: data/weights/maskrcnn_resnet50_fpn_coco.pth  # local state dict; never downloaded
      score_threshold: 0.6
      mask_threshold: 0.5
      min_size: 480         # px, the model's internal resize
      max_size: 640
      device: auto

instances:                  # object instances from the Semantic Gaussians (docs/instances.md)
  eps: 0.06                 # m, DBSCAN neighbourhood radius over the centres of one label's Gaussians (fine: fragments)
  min_samples: 6            # Gaussians within eps for a core point
  voxel_size: 0.02          # m, centres pooled into voxels before DBSCAN (0 = none)
  opacity_floor: 0.3        # less opaque Gaussians are not clustered
  min_class_score: 0.0      # Gaussians whose label's probability is lower are not clustered
  min_gaussians: 30         # smaller clusters are dropped
  min_extent: 0.1           # m, clusters whose largest box side is shorter are dropped
  merge_gap: 0.25           # m: fragments this near merge, nearest first, while the union fits max_extent (0 = off)
  max_extent:               # m, one object's largest horizontal box side (train split's objects: p95 x 1.15 or so)
    {chair: 0.85, sofa: 2.6, plant: 1.2, bed: 2.6, toilet: 0.85, tv_monitor: 1.6}
  split_factor: 0.8         # a cluster wider than max_extent (touching copies) is re-clustered at eps x this, x this again ...
  split_min_eps: 0.03       # m: ... down to this eps, until it splits (0 = off)
  views:                    # the training frames that see an instance, ranked by a goal-like score
    max_views: 3            # kept per instance (the paper renders 3)
    min_pixels: 400         # sensor pixels of the instance a candidate must show
    stride: 4               # depth sampled every k-th sensor pixel for the instance's mask
    surface_radius: 0.05    # m, a depth point this near a member is the instance's
    occlusion_tolerance: 0.05  # m, depth slack of the occlusion test
    distance_range: [0.5, 2.0] # m, camera-to-centroid distances scored 1 (goal-image distances)
    distance_falloff: 1.0   # m, decay of the distance factor outside the range
    target_coverage: 0.1    # frame share at which the area factor saturates
  evaluation:               # evaluation only, against the semantic sensor's objects (never fed back)
    min_pixels: 200         # sensor pixels in some frame for a true object to count as seen
    min_share: 0.5          # share of voting members the matched object must hold
    merge_share: 0.2        # share that makes an object part of a merge

grounding:                  # the selected instance -> a 3D goal (steps/grounding)
  source: match             # match | oracle_goal (the true object's box: the gt_goal ablation)
  eps: 0.1                  # m, DBSCAN radius cleaning the selected instance's member centres
  min_samples: 5
  trim_percent: 2.0         # % of the kept members cut from each end of every axis for the goal box
  candidates: 3             # ranked instances grounded per episode (goal_candidates.csv): the verifying agent's fallbacks

renders:                    # per-instance renders with novel view synthesis (docs/renders.md)
  views_per_instance: 3     # best training views per instance (the paper: 3)
  view_source: both         # training (the paper; the training_views variant) | object_centred | both: object-centred views localize goal cameras better
  width: 240                # px; 120x160 is useless for matching, 240x320 the knee (issue 19's probe)
  height: 320
  hfov: 70.0                # degrees; goal images have 60-120, the sensor 42 (0 = the observation store's: the sensor_renders variant)
  object_min_weight: 0.5    # a pixel is the instance's when its members' composited weight >= this
  gt_renders: false         # colour from the simulator at the same poses (oracle ablation)
  device: auto              # auto | cpu | cuda
  nvs:                      # the paper's c2w_h / c2w_v about the object centre
    n_v: 3                  # 1 (none), 3 (+-15 deg), 5 (+-15, +-30 deg) per direction, base included
    step_deg: 15.0
    direction: vertical     # horizontal | vertical | both (the paper's best non-GT row: vertical, n_v 3)
    object_frame: paper     # paper (forward exact) | level (up exact: horizontal NVS keeps the height)
    drop_blocked: false     # drop novel views whose camera is not in free space (the paper keeps all)
  free_space:               # a camera centre in explored free space (camera_free flag, object views)
    clearance: 0.1          # m to the nearest opaque Gaussian (the agent stands 0.17 m from walls)
    opacity_floor: 0.3
    free_margin: 0.1        # m nearer than the sensor depth = observed free
    min_free_frames: 1
  object_views:             # view_source object_centred / both: cameras in observed free space
    count: 4                # kept per instance
    heights: [0.9, 1.3]     # m above the floor (goal images 0.8-1.5)
    distances: [1.0, 1.5, 2.0]  # m, horizontal, camera -> instance centre (goal images 0.5-2)
    azimuth_step: 30.0      # degrees between candidates
    min_separation: 60.0    # degrees of azimuth between kept views
    score_width: 60         # px, scoring render
    min_visible: 0.5        # unoccluded share of the instance a candidate must show
    target_coverage: 0.1    # image share at which the score's area factor saturates

classifier:                 # the goal-image classifier (docs/classifier.md); trained on the train split
  data:                     # goal-like views of each train scene (python -m steps.world goal-views)
    views_per_category: 160 # per scene, split evenly over the category's objects
    max_views_per_object: 80
    candidates_per_view: 10 # candidate cameras tried per wanted view before an object gives up
    image_size: 128         # px, stored square views (coverage is judged at this size)
    supersample: 2          # the kept view is rendered at image_size x this and area-averaged
    retexture_share: 0.0    # share of each object's views rendered in a randomly retextured copy of the scene (docs: no gain measured)
    retexture_sets: 3       # retextured copies per scene (views cycle through them)
    seed: 0                 # added to the master seed
  model:
    arch: resnet18          # resnet18 | resnet34 | resnet50 (torchvision)
    input_size: 64          # px, square network input
    weights: ""             # "" = from scratch; else a local torchvision ImageNet state dict (never downloaded)
  train:
    epochs: 10
    images_per_epoch: 2400  # drawn class-balanced each epoch
    batch_size: 32
    lr: 2.0e-3              # AdamW, cosine decay over all steps
    weight_decay: 5.0e-4
    label_smoothing: 0.1
    holdout_share: 0.2      # share of each category's objects held out for early stopping (whole objects)
    holdout_views_per_object: 16  # views of a held-out object that are scored
    patience: 5             # epochs without a better held-out balanced accuracy before stopping
    seed: 0                 # added to the master seed
    device: cpu             # cpu | cuda | auto (training and classify_goals' predictions)
  predict:
    prior: objects          # objects: output x the training objects' category shares (the goal prior; training is class-balanced) | uniform
  augment:                  # per training image, seeded
    crop_scale: [0.55, 1.0] # area share of the random crop
    crop_ratio: [0.8, 1.25] # aspect ratio range of the crop
    flip: true              # horizontal flip with probability 0.5
    brightness: 0.3         # factor drawn from [1 - b, 1 + b]
    contrast: 0.3
    saturation: 0.4
    hue: 0.08               # hue shift drawn from [-h, h] turns
    grayscale_probability: 0.05
    blur_probability: 0.3
    blur_sigma: [0.3, 1.2]  # px at the network input

matching:                   # goal image vs per-instance renders: match tables and i_max (docs/matching.md)
  matcher: disk_lightglue   # disk_lightglue | sift | random | oracle (evaluation only)
  features:                 # extracted once per render and once per goal image
    disk: {max_keypoints: 2048, window_size: 5, score_threshold: 0.0}   # the paper: 2048 keypoints
    sift: {max_keypoints: 2048, contrast_threshold: 0.04, edge_threshold: 10.0, sigma: 1.6}
    render_max_side: 0      # px, longer side of the renders before extraction (0 = as stored)
    goal_max_side: 256      # px, likewise for the goal images (stored 512 x 512; 256 matches better, bench_matching)
    descriptor_dtype: float16
  first_pass:               # mutual nearest neighbours + ratio test ranks every render
    ratio: 0.95
    mutual: true
    geometric_top: 0        # this many best-ranked renders re-ranked by their matches' MAGSAC F inliers (0 = off; the geometric_first_pass variant)
    geometric_threshold: 3.0  # px of the feature images
    geometric_iters: 500
  rescore:                  # the full matcher re-scores these (top_k 0 = all, the paper)
    top_k: 4
    max_per_instance: 1
    escalate_top_k: 0       # unsure localization (no pose, no fitting candidate, agreement < escalate_below): re-score this many and localize again (0 = never; the escalate variant)
    escalate_below: 0.5
  lightglue: {depth_confidence: 0.95, width_confidence: 0.99, filter_threshold: 0.1}
  sift_ratio: 0.8           # Lowe's ratio of the sift matcher
  geometry: {verify: false, threshold: 3.0, confidence: 0.999, max_iters: 2000}   # RANSAC F inliers (px)
  localize:                 # beyond the paper: PnP of the goal camera on the renders' depth, then the candidate centred in its view
    enabled: true           # false: i_max by Omega alone (the paper; the paper_match variant)
    min_inliers: 12         # PnP RANSAC inliers a pose hypothesis needs
    reprojection_px: 4.0    # px of the goal feature image
    max_iters: 1000
    confidence: 0.999
    resolution: 96          # px, square map render from each hypothesis: colour check against the goal image, visibility
    agreement_blocks: 1     # colour check: mean NCC over this x this tiles (1 = the whole image; the block_agreement variant: 4)
    centre_sigma: 0.3       # visibility weight: a Gaussian of 0.3 x resolution px about the centre
    min_visible: 1.0        # weighted pixels the best candidate needs (else i_max by Omega)
    prior_power: 0.0        # rank by visibility x p(category)^this (0: visibility alone)
    min_object_coverage: 0.6  # a candidate fits the goal image if the view shows this share of its projection (IIN: 0.7-0.95)
    min_frame_coverage: 0.01  # ... and fills this share of the view; the best-agreeing pose with a fitting candidate wins (both 0: no fit test)
  score: inliers            # Omega: matches (the paper) | inliers (RANSAC F; better in bench_matching)
  object_mask_dilate: 4     # px around the renders' object masks, for score object_inliers
  min_score: 0              # best Omega below this selects no instance
  candidate_fallback: next_category   # predicted category without instances: none | next_category | all
  top_categories: 3         # with use_classifier: instances of the k most probable categories (1 = the paper: the predicted one; the top1 variant)
  use_classifier: false     # candidates: every instance (true: the classifier's top_categories; the classifier variant); with localize, all candidates win
  device: auto              # DISK + LightGlue: auto (cuda when present) | cpu | cuda

navmap:                     # bird's-eye navigation map from the Semantic Gaussians (docs/navigation.md)
  cell: 0.05                # m, map cell and voxel footprint
  voxel_height: 0.05        # m
  opacity_floor: 0.3        # less opaque Gaussians are not projected
  min_points: 1             # Gaussians a voxel must hold to be occupied
  obstacle_band: [0.1, 1.41]  # m above the floor: occupied voxels in it are obstacles (agent height)
  floor_band: [-0.1, 0.05]  # m about the floor: occupied voxels in it are floor evidence
  floor_close_radius: 2.0   # cells, closing that fills holes in the floor evidence
  explored_free: true       # also the floor the stored depth frames saw (free-space carving) is free
  explored_stride: 8        # depth pixels used for that carving: every k-th row and column
  margin: 0.5               # m of unknown border around the Gaussians
  largest_component: true   # the stored navigable grid keeps its largest connected region

navigation:                 # the GaussNav agent (docs/navigation.md)
  obstacle_margin: 0.05     # m added to agent.radius when dilating obstacles for planning
  step_margin: 0.02         # m added to agent.radius for the forward-step collision check
  min_progress: 0.02        # m of field distance a chosen forward step must gain
  search_expansions: 4000   # states of the fallback action search
  blocked_ahead: [0.2, 0.3] # m ahead marked as obstacle after a blocked forward step
  blocked_half_width: 0.1   # m either side of the heading
  max_collisions: 40        # blocked steps before giving up (STOP)
  face_goal: true           # turn to face the object before STOP
  goal:                     # the stop region near the grounded box
    min_distance: 0.0       # m, floor-plane distance from the box, at least
    max_distance: 0.7       # m, at most (view points lie within 1.0 m)
    min_view_share: 0.5     # share of the box's footprint a preferred stop cell sees unobstructed
    box_pad: 2              # cells around the box whose obstacles do not hide it
    fallback_slack: 0.1     # m beyond the nearest reachable distance if no cell is within max_distance
  verify:                   # beyond the paper: on arrival match the live frame with the goal image (matching's extractor + matcher)
    enabled: false
    min_inliers: 15         # RANSAC F inliers that accept a candidate; below, go on to the next-ranked one (bench/bench_verify.py, train split)
    max_candidates: 3       # candidates tried at most (grounding.candidates of them are grounded); the last is accepted
    max_side: 320           # px, the live frame's longer side before feature extraction (the renders' scale)

tables:                     # which variants fill which of the paper's tables (results/<split>/tables/)
  reference: default        # rows are compared (paired, same episodes) with this variant
  main: [default, gt_match, gt_goal]
  ablations: [default, paper_match, no_fit, training_views, sensor_renders, classifier, top1, uniform_prior, no_match, no_nvs, sift, gt_match, gt_goal, noisy_seg, verify]
  error_analysis: [default, gt_match, gt_goal]
  nvs: [no_nvs, gt_nvs_1, nvs_h3, nvs_h5, default, nvs_v5, gt_nvs_h3, gt_nvs_h5, gt_nvs_v3, gt_nvs_v5]
  classifier: {with: classifier, without: default}
  instances: [default, noisy_seg]
  labels:
    default: GaussNav
    no_classifier: GaussNav w.o. Classifier
    no_match: GaussNav w.o. Match
    no_nvs: GaussNav w.o. NVS
    sift: GaussNav w. SIFT
    gt_match: GaussNav w. GT Match
    gt_goal: GaussNav w. GT Goal Localization
    noisy_seg: GaussNav, noisy segmentation
    verify: GaussNav + verification on arrival
    top1: GaussNav, predicted category only
    top2: GaussNav, two most probable categories
    paper_match: GaussNav, i_max by matches (no goal-camera localization)
    no_fit: GaussNav, localized view without the goal-image fit test
    object_score: GaussNav, inliers on the object, top 6 re-scored
    block_agreement: GaussNav, pose hypotheses by tiled colour NCC
    geometric_first_pass: GaussNav, first pass re-ranked by F inliers
    rescore_8: GaussNav, eight instances re-scored
    block_rescore_8: GaussNav, eight re-scored, hypotheses by tiled colour NCC
    escalate: GaussNav, tiled colour NCC, eight re-scored when the localization is unsure
    soft_prior: GaussNav, localized view weighted by the classifier's probabilities
    training_views: GaussNav, training views only (no object-centred views)
    sensor_renders: GaussNav, renders at the sensor's 42 deg hfov
    classifier: GaussNav, candidates of the three most probable categories
    uniform_prior: GaussNav, classifier (top 3) without the goal prior
    gt_nvs_1: GT original n_v=1
    nvs_h3: horizontal n_v=3
    nvs_h5: horizontal n_v=5
    nvs_v5: vertical n_v=5
    gt_nvs_h3: GT horizontal n_v=3
    gt_nvs_h5: GT horizontal n_v=5
    gt_nvs_v3: GT vertical n_v=3
    gt_nvs_v5: GT vertical n_v=5

variants:                   # the paper's ablations: name -> overrides (README, "Variants"); a variant
                            # recomputes only the stages whose keys it changes and reuses the rest
  no_classifier: {matching: {use_classifier: false}}      # every instance is a candidate (as in the default: the paper's name of it)
  classifier: {matching: {use_classifier: true}}           # candidates of the classifier's three most probable categories
  no_match: {matching: {matcher: random}}                  # a random instance of the predicted category
  no_nvs: {renders: {nvs: {n_v: 1}}}                       # training views only
  sift: {matching: {matcher: sift}}                        # OpenCV SIFT + ratio test
  gt_match: {matching: {matcher: oracle}}                  # the true instance (evaluation only)
  gt_goal: {grounding: {source: oracle_goal}}              # the true object's box ("perfect goal localization")
  verify: {navigation: {verify: {enabled: true}}}          # beyond the paper: verify on arrival, fall back to the next-ranked candidate
  top1: {matching: {use_classifier: true, top_categories: 1}}   # candidates of the predicted category only (the paper's use of the classifier)
  top2: {matching: {use_classifier: true, top_categories: 2}}   # candidates of the two most probable categories
  paper_match: {matching: {localize: {enabled: false}, rescore: {top_k: 2}}}   # the paper's i_max: the most matches (RANSAC inliers), no goal-camera localization
  no_fit: {matching: {localize: {min_object_coverage: 0.0, min_frame_coverage: 0.0}}}   # the localized view without the goal-image fit test: best colour agreement, most visible candidate
  object_score: {matching: {score: object_inliers, rescore: {top_k: 6}}}   # Omega: RANSAC inliers on the instance itself, six renders re-scored
  block_agreement: {matching: {localize: {agreement_blocks: 4}}}   # pose hypotheses by the mean colour NCC of 4 x 4 tiles, not of the whole view
  geometric_first_pass: {matching: {first_pass: {geometric_top: 60}}}   # the 60 renders with the most first-pass matches re-ranked by those matches' F inliers
  rescore_8: {matching: {rescore: {top_k: 8}}}             # eight instances re-scored by LightGlue instead of four
  block_rescore_8: {matching: {localize: {agreement_blocks: 4}, rescore: {top_k: 8}}}   # both: eight re-scored, hypotheses by tiled NCC
  escalate: {matching: {localize: {agreement_blocks: 4}, rescore: {escalate_top_k: 8, escalate_below: 0.5}}}   # tiled NCC; four re-scored, eight where the localization is unsure
  soft_prior: {matching: {use_classifier: true, top_categories: 6, localize: {prior_power: 1.0}}}   # every instance a candidate; the localized view's candidates weighted by p(category)
  training_views: {renders: {view_source: training}}      # renders from the training views only (the paper), no object-centred cameras
  sensor_renders: {renders: {hfov: 0}}                     # every render at the sensor's 42 deg hfov instead of 70 (goal images: 60-120 deg)
  uniform_prior: {classifier: {predict: {prior: uniform}}, matching: {use_classifier: true}}   # the classifier variant without the training objects' prior
  noisy_seg: {mapping: {segmentation: {source: noisy}}}    # segmentation noise on
  gt_nvs_1: {renders: {gt_renders: true, nvs: {n_v: 1}}}   # the NVS table: simulator renders ("GT")
  nvs_h3: {renders: {nvs: {n_v: 3, direction: horizontal}}}
  nvs_h5: {renders: {nvs: {n_v: 5, direction: horizontal}}}
  nvs_v5: {renders: {nvs: {n_v: 5, direction: vertical}}}
  gt_nvs_h3: {renders: {gt_renders: true, nvs: {n_v: 3, direction: horizontal}}}
  gt_nvs_h5: {renders: {gt_renders: true, nvs: {n_v: 5, direction: horizontal}}}
  gt_nvs_v3: {renders: {gt_renders: true, nvs: {n_v: 3, direction: vertical}}}
  gt_nvs_v5: {renders: {gt_renders: true, nvs: {n_v: 5, direction: vertical}}}
