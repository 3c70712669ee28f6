# @package _global_
# The branching experiment with latent actions learnt from the videos alone (LAQ; vlv.labels.latent): no
# interaction, no inverse model; Q-learning over the K latents. TD(0) and MC ignore actions, so only dqn:
#   python -m vlv.train +sweep=branching_latent seed=0,1,2
#   python -m vlv.train +sweep=branching_latent seed=0,1,2 branching.latent.k=3,8,32     (K as a sweep)
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: branching
      model: dqn
      branching.actions: latent
