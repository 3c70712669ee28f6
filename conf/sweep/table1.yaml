# @package _global_
# Every row of Table 1, three seeds: python -m vlv.train +sweep=table1 (the RL rows are the slow ones)
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: topological_exploration,detection_seeker,rl_rgbd_resnet_sparse_100k,rl_rgbd_resnet_dense,rl_rgbd_3cnn_dense,rl_rgb_resnet_dense,rl_depth_3cnn_dense,bc_yt,bc_rl_yt,vlv_yt,bc_syn,bc_rl_syn,vlv_syn,strong_sup,strong_sup_vlv
      seed: 0,1,2
