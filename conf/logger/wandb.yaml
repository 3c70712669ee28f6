# W&B (offline unless mode=online; `wandb sync <run dir>/wandb` uploads later) plus CSV, always.
wandb:
  project: vlv
  mode: offline           # offline | online | disabled
  group: ${oc.select:experiment_name,default}
  tags: []
csv: true
tensorboard: false
