# @package _global_
# Reward 1 where the camera is truly within the success distance of an instance.
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: true_rewards, label: "+ true rewards", order: 4, true_actions: false}
reward: {source: true_rewards}
