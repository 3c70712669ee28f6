# @package _global_
# No ablation: every component as the method uses it.
ablation: {name: none, true_actions: false}
