# Ablation: r^c = 1 where the geodesic distance to the nearest instance of c is <= success_distance
# (the evaluation's success rule; needs ground truth; V_syn only).
defaults:
  - /schema/reward/true_rewards@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
source: true_rewards
success_distance: 1.0
