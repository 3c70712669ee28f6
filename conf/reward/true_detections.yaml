# Ablation: r^c = 1 where the simulator says class c is visible in the frame (needs ground truth; V_syn only).
defaults:
  - /schema/reward/true_detections@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
source: true_detections
