# @package _global_
# Table S6: ablations on E_train with oracle stop. Base = V_syn, pseudo-labels, detector rewards, l = (1, 0, 1).
# python -m vlv.train -m +experiment=vlv_syn_ablation ablation=base,true_actions,true_detections,true_rewards,no_video_noise,dcoco_score,pano360
defaults:
  - override /dataset: syn
  - override /model: dqn
  - override /nav: ablation_base
  - override /ablation: base

experiment_name: vlv_syn_ablation
stages: [data, inverse, detector, labels, learner, evaluate]
eval: {split: train, stop: oracle}
table: {name: s6, row: "VLV ablation (${ablation.name})", paper_frames: "40K (E_train)", reward: "-", other: "V_syn"}
