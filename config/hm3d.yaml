# GaussNav on the real IIN benchmark: habitat-sim on HM3D v0.2 with the IIN v3 episodes
# (instance_imagenav_hm3d_v3), merged over the embedded default:
#
#   snakemake --profile config/profiles/slurm --configfile config/hm3d.yaml     # a cluster
#   snakemake --profile config/profiles/local --configfile config/hm3d.yaml     # a workstation
#
# Run from a folder whose data/ is a standard habitat data folder (README "Running on HM3D with
# habitat-sim" lists the downloads):
#   data/scene_datasets/hm3d_v0.2/{val,minival}/<NNNNN-SceneID>/<SceneID>.basis.glb, .basis.navmesh,
#       .semantic.glb, .semantic.txt, and hm3d_v0.2/hm3d_annotated_basis.scene_dataset_config.json
#   data/datasets/instance_imagenav/hm3d/v3/val/val.json.gz and val/content/<SceneID>.json.gz
# Units are in the comments; config/schemas/config.schema.yaml documents every key.

dataset:
  episodes_dir: data/datasets/instance_imagenav/hm3d/v3   # IIN v3: 36 val scenes, 1000 episodes
  splits: [val]             # read from episodes_dir; the classifier's train split stays synthetic
  floor_gap: 1.0            # m; each floor of a multi-floor scene is its own unit (<SceneID>_f<k>)

simulator:
  backend: habitat_sim
  turn_angle: 25.0          # deg: the paper's discrete turns (the IIN v3 benchmark itself uses velocity control)
  forward_step: 0.25        # m
  allow_sliding: false
  success_distance: 0.1     # m, habitat-lab's IIN success
  max_steps: 1000
  sensor:                   # the v3 benchmark's Stretch head camera, at agent.sensor_height 1.31 m
    width: 480              # px
    height: 640             # px
    hfov: 42.0              # deg, RGB (and the semantic sensor)
    depth_hfov: 58.0        # deg, the benchmark's depth camera: resampled onto the RGB camera before mapping
    min_depth: 0.5          # m
    max_depth: 5.0          # m
  habitat:
    scenes_dir: data/scene_datasets   # the episodes' scene_id (hm3d_v0.2/val/...) is relative to this
    scene_dataset_config: ""          # each episode's own (./data/scene_datasets/hm3d_v0.2/hm3d_annotated_basis.scene_dataset_config.json)
    gpu_device_id: 0                  # the GPU the job was given (SLURM sets CUDA_VISIBLE_DEVICES)
    recompute_navmesh: false          # HM3D ships a navmesh for the IIN agent

mapping:
  device: auto              # cuda on the GPU nodes the profiles ask for
renders:
  device: auto
matching:
  device: auto
