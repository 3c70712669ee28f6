# Learners start from random weights (the paper's networks start from ImageNet: pretrain=seg, the default).
defaults:
  - /schema/pretrain/none@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: none
