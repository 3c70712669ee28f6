# @package _global_
# Every row of Table 1, three seeds: python -m vlv.train +sweep=table1 (the RL rows are the slow ones).
# The rows are the experiment files with table.name=table1, in their table.order (vlv.compare.rows).
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: ${vlv_table:table1}
      seed: 0,1,2
