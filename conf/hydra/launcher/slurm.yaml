# SLURM through hydra-submitit-launcher: python -m vlv.train -m hydra/launcher=slurm +sweep=table1
# Adjust partition, GPUs and time to your cluster; every job is one table row (one GPU).
defaults:
  - submitit_slurm

partition: null
gpus_per_node: 1
tasks_per_node: 1
cpus_per_task: 8
mem_gb: 48
timeout_min: 1440
array_parallelism: 32
