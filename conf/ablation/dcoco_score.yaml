# @package _global_
# Also use the detector score when choosing short-term goals (l2 = 1).
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: dcoco_score, label: "+ detector score for short-term goals", order: 6, true_actions: false}
nav: {l2: 1.0}
