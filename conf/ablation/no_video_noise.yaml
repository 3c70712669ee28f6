# @package _global_
# Optimal tours: no random actions in V_syn.
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: no_video_noise, label: "+ no noise in videos", order: 5, true_actions: false}
dataset: {noise_prob: 0.0}
