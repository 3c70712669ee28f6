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
  budget: {tiny: 64, small: 50000, paper: 20000000}
table: {name: table1, order: 6, row: "RL (RGB ResNet), dense", paper_frames: "20M (E_train)", reward: "Dense", other: "-"}
