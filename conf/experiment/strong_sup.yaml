# @package _global_
# Table 1: Strong Supervision Values
defaults:
  - override /dataset: syn
  - override /model: strong
  - override /nav: vlv

experiment_name: strong_sup
stages: [data, detector, learner, calibrate, evaluate]
table: {name: table1, order: 14, row: "Strong Supervision Values", paper_frames: "-", reward: "-", other: "Labelled maps (E_video)"}
