# @package _global_
# Table 1: Ours (VLV), V_yt
defaults:
  - override /dataset: yt
  - override /model: dqn
  - override /nav: vlv

experiment_name: vlv_yt
stages: [data, inverse, detector, labels, learner, calibrate, evaluate]
table: {name: table1, order: 10, row: "Ours (VLV), V_yt", paper_frames: "40K (E_train)", reward: "-", other: "V_yt (pseudo-labelled)"}
