# @package _global_
# Table 1: Topological Exploration
defaults:
  - override /dataset: yt
  - override /model: none
  - override /nav: topological_exploration

experiment_name: topological_exploration
stages: [detector, calibrate, evaluate]
table: {name: table1, order: 1, row: "Topological Exploration", paper_frames: "-", reward: "-", other: "-"}
