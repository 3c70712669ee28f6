# @package _global_
# Beyond the paper: LAQ on V_yt (Chang, Gupta and Gupta, ICLR 2022). K latent actions learnt from
# the videos alone replace psi's labels (no interaction, no inverse model), Double DQN over the latents,
# f(I, c) = max over them, the VLV navigation policy. K as a sweep:
#   python -m vlv.train -m +experiment=laq_yt actions.k=3,8,32
defaults:
  - /actions: latent        # a group train.yaml does not list: added here, so `actions.k=32` etc. override it
  - override /dataset: yt
  - override /model: dqn
  - override /nav: vlv

experiment_name: laq_yt
stages: [data, latent, detector, labels, learner, calibrate, evaluate]
table: {name: table1, order: 16, row: "LAQ (latent actions), V_yt", paper_frames: "0", reward: "-", other: "V_yt (latent actions)"}
