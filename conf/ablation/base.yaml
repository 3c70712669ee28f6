# @package _global_
# Table S6 base: V_syn, pseudo-labelled actions, detector rewards, l = (1, 0, 1) (set by the experiment).
defaults:
  - /schema/ablation/ablation@ablation   # typed keys (vlv.schema)
  - _self_
ablation: {name: base, label: "Base (V_syn, pseudo-labels, detector rewards, l=(1,0,1))", order: 1, true_actions: false}
