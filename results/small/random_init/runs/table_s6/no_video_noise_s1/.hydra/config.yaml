sim:
  world_seed: 0
  renderer: tiny
  image_size: ${scale.image_size}
  grid_resolution: 0.05
  rooms:
  - 5
  - 12
  splits:
    train: 15
    test: 5
    video: 85
scale:
  name: small
  image_size: 64
  houses:
    train: 15
    test: 5
    video: 85
  interaction_frames: 6000
  tours_per_house: 12
  walkthrough:
    videos: 85
    seconds: 180
  inverse:
    steps: 800
    batch: 64
  detector:
    images: 3000
    steps: 1500
    batch: 32
    eval_images: 300
  learner:
    steps: 4000
    batch: 32
  bc:
    steps: 1200
    batch: 16
  test_episodes: 150
  calib_episodes: 30
  max_steps: 500
paths:
  root: ${oc.env:VLV_ROOT,.}
  cache_dir: ${paths.root}/.cache/vlv
  output_dir: null
dataset:
  name: syn
  split: video
  n_houses: ${scale.houses.video}
  tours_per_house: ${scale.tours_per_house}
  noise_prob: 0.0
  min_geodesic: 2.0
  max_geodesic: 8.0
  visible_fraction: 0.002
  seed: 0
  workers: 2
inverse:
  trunk_layers: ${oc.select:scale.inverse.trunk_layers,3}
  width: ${oc.select:scale.inverse.width,32}
  conv_channels: 128
  fc_hidden: 256
  pool: 4
  lr: 0.001
  weight_decay: 0.0001
  pretrained_path: null
  steps: ${scale.inverse.steps}
  batch: ${scale.inverse.batch}
  val_fraction: 0.1
  val_every_n_epochs: 5
  view: 0
  num_workers: 0
  seed: ${seed}
detector:
  name: ours
  arch: unet
  width: 12
  depth: 3
  stem_stride: 2
  lr: 0.002
  weight_decay: 0.0001
  class_weight_power: 0.5
  class_weight_cap: 5.0
  images: ${scale.detector.images}
  steps: ${scale.detector.steps}
  batch: ${scale.detector.batch}
  houses: ${scale.houses.train}
  image_size: ${scale.image_size}
  look_at_prob: 0.7
  score_topk: 0.01
  mask_threshold: 0.5
  min_area: 0.003
  stop_score: 0.75
  eval_images: ${oc.select:scale.detector.eval_images,200}
  renderer: ${sim.renderer}
  seed: ${seed}
reward:
  source: detector
  quantile: 0.1
  views:
  - 0
model:
  name: dqn
  arch: small
  width: 16
  views: 1
  lr: 0.0001
  gamma: 0.99
  batch_size: ${scale.learner.batch}
  steps: ${scale.learner.steps}
  target_sync: 1000
  tau: 0.0
  loss: mse
  double: true
  channels_last: false
  pretrained_path: null
  ckpt_every: 500
  num_workers: 2
nav:
  name: ablation_base
  l1: 1.0
  l2: 0.0
  l3: 1.0
  k: 100
  spread_deg: 7.0
  goal_min: 1.0
  goal_max: 2.0
  goal_fallback_min: 0.5
  node_min_sep: 0.5
  goal_tolerance: 0.3
  too_far_ratio: 1.5
  map_size: 40.0
  map_resolution: 0.05
  max_range: 5.0
eval:
  stop: oracle
  tau: 0.75
  d_grid:
  - 0.5
  - 0.75
  - 1.0
  - 1.25
  - 1.5
  - 1.75
  - 2.0
  calib_episodes: ${scale.calib_episodes}
  workers: 2
  max_steps: ${scale.max_steps}
  episodes: ${scale.test_episodes}
  split: train
  classes:
  - bed
  - chair
  - couch
  - dining_table
  - toilet
  bootstrap: 1000
  seed: 0
  step_policy: sample
  value_fn: learned
  detector: learned
  pictures: 2
ablation:
  name: no_video_noise
  true_actions: false
logger:
  wandb:
    project: vlv
    mode: offline
    group: ${oc.select:experiment_name,default}
    tags: []
  csv: true
  tensorboard: false
trainer:
  accelerator: auto
  devices: auto
  strategy: auto
  precision: 32-true
  log_every_n_steps: 10
  enable_progress_bar: true
seed: 1
torch_threads: null
experiment_name: vlv_syn_ablation
table:
  row: VLV ablation (${ablation.name})
  paper_frames: 40K (E_train)
  reward: '-'
  other: V_syn
stages:
- data
- inverse
- detector
- labels
- learner
- evaluate
