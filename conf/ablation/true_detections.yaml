# @package _global_
# Rewards from the true segmentation (class visible) instead of the detector.
ablation: {name: true_detections, true_actions: false}
reward: {source: true_detections}
