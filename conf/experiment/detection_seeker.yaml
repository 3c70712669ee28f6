# @package _global_
# Table 1: Detection Seeker
defaults:
  - override /dataset: yt
  - override /model: none
  - override /nav: detection_seeker

experiment_name: detection_seeker
stages: [detector, calibrate, evaluate]
table: {name: table1, order: 2, row: "Detection Seeker", paper_frames: "-", reward: "-", other: "-"}
