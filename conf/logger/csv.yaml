# CSV only (no W&B).
defaults:
  - /schema/logger/logger@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.tracking.make_loggers
wandb: null
csv: true
tensorboard: false
