# Ours (VLV): learned value + detector + spatial consistency (supplementary S1 and S4 item 1).
# f_comb = l1 f(I,c) + l2 1[D(I,c) >= 0.5] (1 + D(I,c)) + 0.05 l3 max(10 - d, 0)
defaults:
  - /schema/nav/nav@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.nav.params.NavParams
name: vlv
l1: 1.0
l2: 1.0
l3: 1.0
k: 100              # short-term goals sampled per chosen direction
spread_deg: 7.0     # ... within +- this many degrees of it
goal_min: 1.0       # ... between goal_min and goal_max metres from its node
goal_max: 2.0
goal_fallback_min: 0.5  # ... else (direction blocked within goal_min) between this and goal_min
node_min_sep: 0.5   # no new 12-view scan within this distance (m) of an existing node
goal_tolerance: 0.3 # the low level has reached a short-term goal within this distance (m)
too_far_ratio: 1.5  # ... and gives up when the remaining path exceeds ratio * first estimate + 0.5 m
map_size: 40.0      # metres, square occupancy map centred on the start
map_resolution: 0.05
max_range: 5.0      # depth beyond this (m) is not mapped
