# @package _global_
# Table S6: python -m vlv.train +sweep=ablations
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: vlv_syn_ablation
      ablation: base,true_actions,true_detections,true_rewards,no_video_noise,dcoco_score,pano360
      seed: 0,1,2
