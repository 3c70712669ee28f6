# TensorBoard + CSV: tensorboard --logdir <run dir> --host 127.0.0.1
defaults:
  - /schema/logger/logger@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.tracking.make_loggers
wandb: null
csv: true
tensorboard: true
