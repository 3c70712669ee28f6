# No learned value function: the classical baselines (Topological Exploration, Detection Seeker).
defaults:
  - /schema/model/none@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: none
views: 1
