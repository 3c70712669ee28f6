# @package _global_
# Every row of Table 1 (RL rows come with the RL issue), three seeds: python -m vlv.train +sweep=table1
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: topological_exploration,detection_seeker,bc_yt,bc_syn,vlv_yt,vlv_syn,strong_sup,strong_sup_vlv
      seed: 0,1,2
