# @package _global_
# The branching experiment for the three learners: python -m vlv.train +sweep=branching
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: branching
      model: dqn,td0,mc
