# @package _global_
# Table 1: RL (RGB-D ResNet+3CNN), 100K (E_train) frames, Sparse reward (paper: End-to-End RL; supplementary S4 item 2).
# PPO (sb3-contrib RecurrentPPO) trained by direct interaction; evaluated by vlv.evaluate in oracle and policy stop.
defaults:
  - override /model: ppo

experiment_name: rl_rgbd_resnet_sparse_100k
stages: [detector, learner, calibrate, evaluate]   # the detector is the policy-stop criterion's
model:
  sensors: rgbd
  rgb_encoder: resnet
  reward: sparse
  env_splits: [train]
  paper_frames: 100000   # the paper's budget for this row (scale.rl: how much runs)
table: {name: table1, order: 3, row: "RL (RGB-D ResNet+3CNN), 100K, sparse", paper_frames: "100K (E_train)", reward: "Sparse", other: "-"}
