# @package _global_
# Optimal tours: no random actions in V_syn.
ablation: {name: no_video_noise, label: "+ no noise in videos", order: 5, true_actions: false}
dataset: {noise_prob: 0.0}
