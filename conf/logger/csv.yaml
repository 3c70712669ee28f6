# CSV only (no W&B).
wandb: null
csv: true
tensorboard: false
