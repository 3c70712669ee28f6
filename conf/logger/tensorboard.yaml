# TensorBoard + CSV: tensorboard --logdir <run dir> --host 127.0.0.1
wandb: null
csv: true
tensorboard: true
