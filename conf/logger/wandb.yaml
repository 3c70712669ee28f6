# W&B (offline unless mode=online; `wandb sync <run dir>/wandb` uploads later) plus CSV, always.
defaults:
  - /schema/logger/logger@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.tracking.make_loggers
wandb:
  project: vlv
  mode: offline           # offline | online | disabled
  group: ${oc.select:experiment_name,default}
  tags: []
csv: true
tensorboard: false
