# @package _global_
# Optimal tours: no random actions in V_syn.
ablation: {name: no_video_noise, true_actions: false}
dataset: {noise_prob: 0.0}
