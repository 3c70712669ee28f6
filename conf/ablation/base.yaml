# @package _global_
# Table S6 base: V_syn, pseudo-labelled actions, detector rewards, l = (1, 0, 1) (set by the experiment).
ablation: {name: base, true_actions: false}
