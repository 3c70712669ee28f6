# @package _global_
# "Is action pseudo-labeling necessary?": Q-learning (dqn) reaches G_near, TD(0) and MC follow the videos
# to G_far. One learner per run: python -m vlv.train +experiment=branching model=td0
# All three: python -m vlv.train +sweep=branching       (vlv.learn.branching.run_branching)
defaults:
  - override /model: dqn

experiment_name: branching
stages: [branching]
table: {row: "Branching environment (${model.name})", paper_frames: "-", reward: "true", other: "T1/T2/T3 videos"}

model:                    # small, fast nets: the world has a few hundred states
  arch: small
  width: 4
  lr: 3.0e-3
  gamma: 0.9              # a shorter horizon than the paper's 0.99 makes the gaps between routes larger
  tau: 0.1                # Polyak target (dqn, td0)
  batch_size: 64
  steps: 500
  num_workers: 0

branching:
  videos: 200             # 50 / 49.5 / 0.5 %: 100 T1, 99 T2, 1 T3 (at least one T3)
  mix: [0.5, 0.495, 0.005]
  far: 14                 # corridor cells from the branch point to G_far (G_near: 6 moves)
  image_size: 14          # 7 x 7 egocentric cells, 2 px each
  look_prob: 0.0          # > 0: the videographer glances sideways at a cell with this probability
  rollouts: 20            # greedy episodes from random starts in S
  max_steps: 60
  seed: ${seed}
