# @package _global_
# Table 1: RL (RGB-D ResNet+3CNN), 10M (E_train + E_video) frames, Dense reward (paper: End-to-End RL; supplementary S4 item 2).
# PPO (sb3-contrib RecurrentPPO) trained by direct interaction; evaluated by vlv.evaluate in oracle and policy stop.
defaults:
  - override /model: ppo

experiment_name: rl_rgbd_resnet_dense
stages: [detector, learner, calibrate, evaluate]   # the detector is the policy-stop criterion's
model:
  sensors: rgbd
  rgb_encoder: resnet
  reward: dense
  env_splits: [train, video]
  paper_frames: 10000000   # the paper's budget for this row (scale.rl: how much runs)
table: {name: table1, order: 4, row: "RL (RGB-D ResNet+3CNN), dense", paper_frames: "10M (E_train + E_video)", reward: "Dense", other: "-"}
