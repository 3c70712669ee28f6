# @package _global_
# No ablation: every component as the method uses it.
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: none, true_actions: false}
