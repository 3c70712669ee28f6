# @package _global_
# Train on 360-degree videos: the Q-network sees V_syn's 4-view panorama.
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: pano360, label: "+ 360-degree videos", order: 7, true_actions: false}
model: {views: 4}
