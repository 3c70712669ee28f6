# @package _global_
# Table 1: RL (Depth 3CNN), 38M (E_train) frames, Dense reward (paper: End-to-End RL; supplementary S4 item 2).
# PPO (sb3-contrib RecurrentPPO) trained by direct interaction; evaluated by vlv.evaluate in oracle and policy stop.
defaults:
  - override /model: ppo

experiment_name: rl_depth_3cnn_dense
stages: [detector, learner, calibrate, evaluate]   # the detector is the policy-stop criterion's
model:
  sensors: depth
  rgb_encoder: 3cnn
  reward: dense
  env_splits: [train]
  paper_frames: 38000000   # the paper's budget for this row (scale.rl: how much runs)
table: {name: table1, order: 7, row: "RL (Depth 3CNN), dense", paper_frames: "38M (E_train)", reward: "Dense", other: "-"}
