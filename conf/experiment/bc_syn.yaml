# @package _global_
# Table 1: Behavior Cloning, V_syn
defaults:
  - override /dataset: syn
  - override /model: bc
  - override /nav: vlv

experiment_name: bc_syn
stages: [data, inverse, detector, labels, learner, calibrate, evaluate]
table: {name: table1, order: 11, row: "Behavior Cloning, V_syn", paper_frames: "40K (E_train)", reward: "-", other: "V_syn (pseudo-labelled)"}
