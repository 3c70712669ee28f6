sim:
  world_seed: 0
  renderer: tiny
  image_size: 64
  grid_resolution: 0.05
  rooms:
  - 5
  - 12
  one_finish: 0.0
  style: v1
  splits:
    train: 15
    test: 5
    video: 85
scale:
  name: medium
  image_size: 64
  houses:
    train: 15
    test: 5
    video: 85
    external: 15
  interaction_frames: 6000
  tours_per_house: 12
  walkthrough:
    videos: 900
    seconds: 180
    render_every: 45
    width: 160
    height: 120
  net:
    arch: small
  inverse:
    steps: 800
    batch: 64
    trunk_layers: 3
    width: 32
  latent:
    steps: 800
    batch: 64
  detector:
    steps: 1500
    batch: 32
    images: 3000
    eval_images: 300
  pretrain:
    steps: 8000
    batch: 32
    images: 10000
    eval_images: 300
  learner:
    steps: 100000
    batch: 32
    trunk: frozen
  bc:
    steps: 1200
    batch: 16
  ppo:
    rgb_arch: small
    rgb_width: 16
    cnn_dim: 128
    hidden: 128
    n_envs: 2
    rollout: 128
  rl:
    frames: 50000
    paper_up_to: 100000
  test_episodes: 150
  calib_episodes: 30
  max_steps: 500
paths:
  root: /work/runs/medium/root
  cache_dir: /work/runs/medium/root/.cache/vlv
  output_dir: null
dataset:
  name: yt
  video_dir: null
  sample_every_s: 1.5
  extensions:
  - mp4
  - avi
  - mov
  - mkv
  - webm
  min_frames: 2
  filters:
    dark_threshold: 20.0
    blur_threshold: 10.0
    duplicate_threshold: 1.5
    person_threshold: 0.5
    analysis_size: 160
  person_detector: null
inverse:
  trunk_layers: 3
  width: 32
  conv_channels: 128
  fc_hidden: 256
  pool: 4
  lr: 0.001
  weight_decay: 0.0001
  pretrained_path: null
  channels_last: false
  steps: 800
  batch: 64
  val_fraction: 0.1
  val_every_n_epochs: 5
  view: 0
  num_workers: 0
  seed: 2
detector:
  _target_: vlv.labels.detector.train_detector
  name: ours
  arch: unet
  width: 12
  depth: 3
  stem_stride: 2
  channels_last: true
  lr: 0.002
  weight_decay: 0.0001
  class_weight_power: 0.5
  class_weight_cap: 5.0
  images: 3000
  steps: 1500
  batch: 32
  split: external
  houses: 15
  image_size: 64
  look_at_prob: 0.7
  score_topk: 0.01
  mask_threshold: 0.5
  min_area: 0.003
  eval_images: 300
  renderer: tiny
  seed: 2
reward:
  source: detector
  rule: top_detections
  quantile: 0.1
  fires_at: 0.5
  thresholds:
  - 0.97
  - 0.974
  - 0.951
  - 0.733
  - 0.706
  views:
  - 0
model:
  _target_: vlv.learn.dqn.DQNLearner
  name: dqn
  steps: 100000
  batch_size: 32
  ckpt_every: 500
  snapshots: []
  num_workers: 2
  arch: small
  width: 16
  views: 1
  fusion: early
  lr: 0.0001
  gamma: 0.99
  target_sync: 1000
  tau: 0.0
  loss: mse
  channels_last: true
  compile: false
  pretrained_path: null
  trunk: frozen
  double: true
  return_bound: false
  n_step: 1
nav:
  _target_: vlv.nav.params.NavParams
  name: vlv
  l1: 1.0
  l2: 1.0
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
  stop: both
  tau: 0.75
  d_grid:
  - 0.5
  - 0.75
  - 1.0
  - 1.25
  - 1.5
  - 1.75
  - 2.0
  calib_episodes: 30
  workers: 1
  max_steps: 500
  episodes: 150
  split: test
  classes:
  - bed
  - chair
  - couch
  - dining_table
  - toilet
  bootstrap: 1000
  spl_reference: nearest_instance
  seed: 0
  step_policy: sample
  value_fn: learned
  oracle_gamma: 0.95
  detector: learned
  pictures: 2
pretrain:
  name: seg
  split: external
  houses: 15
  images: 10000
  steps: 8000
  batch: 32
  eval_images: 300
  lr: 0.002
  weight_decay: 0.0001
  channels_last: true
  class_weight_power: 0.5
  class_weight_cap: 5.0
  room_types: false
  look_at_prob: 0.7
  renderer: tiny
  seed: 0
ablation:
  name: none
  true_actions: false
  label: null
  order: null
logger:
  _target_: vlv.tracking.make_loggers
  _partial_: true
  wandb:
    project: vlv
    mode: offline
    group: vlv_yt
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
seed: 2
torch_threads: null
experiment_name: vlv_yt
table:
  name: table1
  order: 10
  row: Ours (VLV), V_yt
  paper_frames: 40K (E_train)
  reward: '-'
  other: V_yt (pseudo-labelled)
stages:
- data
- inverse
- detector
- labels
- learner
- calibrate
- evaluate
prefetch: []
rebuild: []
