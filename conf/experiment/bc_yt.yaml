# @package _global_
# Table 1: Behavior Cloning, V_yt
defaults:
  - override /dataset: yt
  - override /model: bc
  - override /nav: vlv

experiment_name: bc_yt
stages: [data, inverse, detector, labels, learner, calibrate, evaluate]
table: {name: table1, order: 8, row: "Behavior Cloning, V_yt", paper_frames: "40K (E_train)", reward: "-", other: "V_yt (pseudo-labelled)"}
