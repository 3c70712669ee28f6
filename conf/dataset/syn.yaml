# V_syn (supplementary "Generation of V_syn"): shortest-path tours between random pairs of points in
# E_video houses, a random action with probability `noise_prob` at each step (then replanning),
# 4 views per step (front, left, back, right), with true actions, poses and distances.
defaults:
  - /schema/dataset/syn@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: syn
split: video
n_houses: ${scale.houses.video}
tours_per_house: ${scale.tours_per_house}
noise_prob: 0.2              # 0 for the no-noise ablation (ablation=no_video_noise)
min_geodesic: 2.0            # metres between start and goal (paper: ~40 steps per tour)
max_geodesic: 8.0            # (a mean of ~40 steps per tour with 20% noise, as in the paper)
visible_fraction: 0.002      # a class is "visible" when it covers this share of the front view
seed: 0
workers: 2
