# Interaction data in E_train (paper, "Action Grounding"): a robot executing random actions, with the
# true action of every transition; trains the inverse model psi. Sizes come from `scale`.
defaults:
  - /schema/dataset/interaction@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: interaction
split: train
n_houses: ${scale.houses.train}
n_frames: ${scale.interaction_frames}      # frames in total, split evenly over the houses
action_probs: [0.6, 0.2, 0.2]              # forward, left, right
episode_len: [10, 60]                      # frames per episode (uniform); each restarts at a random pose
seed: 0                                    # data seed (with sim.world_seed it fixes every frame)
workers: 2                                 # processes, one house at a time each
