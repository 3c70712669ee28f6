# @package _global_
# The simulator's true actions instead of the inverse model's pseudo-labels.
ablation: {name: true_actions, true_actions: true}
