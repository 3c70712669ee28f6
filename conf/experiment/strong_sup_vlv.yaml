# @package _global_
# Table 1: Strong Supervision + VLV
defaults:
  - override /dataset: syn
  - override /model: strong_vlv
  - override /nav: vlv

experiment_name: strong_sup_vlv
stages: [data, inverse, detector, labels, learner, calibrate, evaluate]
table: {name: table1, order: 15, row: "Strong Supervision + VLV", paper_frames: "40K (E_train)", reward: "-", other: "Labelled maps (E_video) + V_yt"}
