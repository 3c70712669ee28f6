# Detection Seeker: topological exploration that also seeks detections (supplementary S1 and S4 item 1).
# f_comb = l1 f(I,c) + l2 1[D(I,c) >= 0.5] (1 + D(I,c)) + 0.05 l3 max(10 - d, 0)
defaults:
  - vlv       # the goals, map and low level of Ours (VLV); only the weights differ
  - _self_
name: detection_seeker
l1: 0.0
l2: 1.0
l3: 1.0
