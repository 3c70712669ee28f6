# @package _global_
# Table 1: Ours (VLV), V_syn
defaults:
  - override /dataset: syn
  - override /model: dqn
  - override /nav: vlv

experiment_name: vlv_syn
stages: [data, inverse, detector, labels, learner, calibrate, evaluate]
table: {name: table1, order: 13, row: "Ours (VLV), V_syn", paper_frames: "40K (E_train)", reward: "-", other: "V_syn (pseudo-labelled)"}
