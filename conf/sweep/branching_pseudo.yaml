# @package _global_
# The branching experiment with pseudo-labelled actions (the paper's setting): psi, trained on random-action
# interaction in the branching world, labels the videos. TD(0) and MC ignore actions, so only Q-learning:
#   python -m vlv.train +sweep=branching_pseudo seed=0,1,2
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: branching
      model: dqn
      branching.actions: pseudo
