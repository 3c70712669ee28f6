# @package _global_
# Rewards from the true segmentation (class visible) instead of the detector.
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: true_detections, label: "+ true detections", order: 3, true_actions: false}
reward: {source: true_detections}
