# @package _global_
# Table 1: RL (RGB ResNet), 20M (E_train) frames, Dense reward (paper: End-to-End RL; supplementary S4 item 2).
# PPO (sb3-contrib RecurrentPPO) trained by direct interaction; evaluated by vlv.evaluate in oracle and policy stop.
defaults:
  - override /model: ppo

experiment_name: rl_rgb_resnet_dense
stages: [detector, learner, calibrate, evaluate]   # the detector is the policy-stop criterion's
model:
  sensors: rgb
  rgb_encoder: resnet
  reward: dense
  env_splits: [train]
  paper_frames: 20000000   # the paper's budget for this row (scale.rl: how much runs)
table: {name: table1, order: 6, row: "RL (RGB ResNet), dense", paper_frames: "20M (E_train)", reward: "Dense", other: "-"}
