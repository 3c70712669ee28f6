# @package _global_
# Table S6: python -m vlv.train +sweep=ablations. The rows are the ablation files that give
# ablation.order (vlv.compare.rows), each on the base experiment, three seeds.
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: vlv_syn_ablation
      ablation: ${vlv_ablations:}
      seed: 0,1,2
