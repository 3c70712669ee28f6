# @package _global_
# "Is action pseudo-labeling necessary?": Q-learning (dqn) reaches G_near, TD(0) and MC follow the videos
# to G_far. One learner per run: python -m vlv.train +experiment=branching model=td0
# All three: python -m vlv.train +sweep=branching       (vlv.studies.branching.experiment.run_branching)
# Pseudo-labelled actions: python -m vlv.train +sweep=branching_pseudo  (branching.actions=pseudo)
# Latent actions from the videos alone (LAQ): python -m vlv.train +sweep=branching_latent  (branching.actions=latent)
defaults:
  - override /model: dqn

experiment_name: branching
stages: [branching]
table: {name: branching, row: "Branching environment (${model.name})", paper_frames: "-", reward: "true", other: "T1/T2/T3 videos"}

model:                    # small, fast nets: the world has a few hundred states
  arch: small
  width: 4
  lr: 3.0e-3
  gamma: 0.99             # the paper's discount
  tau: 0.1                # Polyak target (dqn, td0)
  batch_size: 256         # the one T3 transition (FORWARD into G_near) is 1 quadruple in ~5,650: at
  steps: 2000             # 2000 x 64 it is drawn ~23 times and seed 1 never fits it; 2000 x 256: ~90
  num_workers: 0

branching:
  videos: 200             # 50 / 49.5 / 0.5 %: 100 T1, 99 T2, 1 T3 (at least one T3)
  mix: [0.5, 0.495, 0.005]
  far: 14                 # corridor cells from the branch point to G_far (G_near: 6 moves)
  image_size: 14          # 7 x 7 egocentric cells, 2 px each
  look_prob: 0.1          # the videographer glances sideways (and back) at a cell with this probability:
                          # without glances a turn is never seen off the branch points, and the max over
                          # those untrained actions inflates every Q target (docs/results.md, Branching)
  rollouts: 20            # greedy episodes from random starts in S
  max_steps: 60
  actions: "true"         # true: the videos' true actions | pseudo: psi's labels (psi below) | latent: latents below
  inverse:                # psi: vlv.labels.inverse.InverseModel on random-action interaction here
    episodes: 200         # random starts, uniformly random moves, true labels
    length: 30
    val_fraction: 0.2     # held-out episodes: the reported accuracy
    steps: 600
    batch: 64
  latent:                 # latent actions (vlv.labels.latent) learnt from the videos' frames, no interaction
    k: 8                  # latent codes (those no transition uses are dropped: the Q-net's heads)
    target_size: 7        # the 7 x 7 cells of a view, one pooled pixel each
    steps: 1000
    batch: 128
  seed: ${seed}
