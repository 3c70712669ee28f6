# Every detection rewarded: r^c = 1 wherever the detector fires on c (score >= fires_at), not
# only on the top 10% of its detections. The rewards then reach as far as the detector sees (recall
# 0.31-0.69 on V_syn against 0.04-0.17 for the paper's rule): results/small/reward_reach/.
defaults:
  - detector
  - _self_
quantile: 1.0
