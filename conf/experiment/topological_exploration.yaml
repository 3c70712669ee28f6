# @package _global_
# Table 1: Topological Exploration
defaults:
  - override /dataset: yt
  - override /model: none
  - override /nav: topological_exploration

experiment_name: topological_exploration
stages: [detector, calibrate, evaluate]
table: {row: "Topological Exploration", paper_frames: "-", reward: "-", other: "-"}
