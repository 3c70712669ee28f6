# @package _global_
# The simulator's true actions instead of the inverse model's pseudo-labels.
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: true_actions, label: "+ true actions", order: 2, true_actions: true}
