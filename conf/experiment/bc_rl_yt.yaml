# @package _global_
# Table 1: Behavior Cloning + RL, V_yt: the BC policy (model.bc: bc_yt with an LSTM core) fine-tuned by dense-reward PPO.
defaults:
  - /model@model.bc: bc     # the BC policy that initialises the RL one (the learner stage trains it first)
  - override /dataset: yt
  - override /model: ppo
  - override /nav: vlv

experiment_name: bc_rl_yt
stages: [data, inverse, detector, labels, learner, calibrate, evaluate]
model:
  init: bc
  bc: {rnn: lstm}            # a BC policy with RecurrentPPO's cell, so PPO starts from all of it
  sensors: rgb
  rgb_encoder: resnet
  rgb_arch: ${model.bc.arch}
  rgb_width: ${model.bc.width}
  rgb_layers: 3
  features_dim: ${model.bc.hidden}
  lstm_hidden: ${model.bc.hidden}
  allow_stop: false
  reward: dense
  env_splits: [train]
  paper_frames: 12000000   # the paper's budget for this row (scale.rl: how much runs)
table: {name: table1, order: 9, row: "Behavior Cloning + RL, V_yt", paper_frames: "12M (E_train)", reward: "Dense", other: "V_yt (pseudo-labelled)"}
