# Every stage in seconds: what the test suite runs (numbers are meaningless, only the plumbing is tested).
defaults:
  - /schema/scale/scale@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: tiny
image_size: 32
houses: {train: 2, test: 1, video: 2, external: 2}   # houses used from each split
interaction_frames: 160
tours_per_house: 2
walkthrough: {videos: 2, seconds: 24, width: 160, height: 120, render_every: 45}
# the learners' networks (Q-network, BC): small = the narrow CPU trunk; paper = the paper's
net: {arch: small}
inverse: {steps: 20, batch: 32, trunk_layers: 3, width: 32}
latent: {steps: 20, batch: 32}
detector: {images: 48, steps: 20, batch: 16, eval_images: 16}
pretrain: {images: 48, steps: 20, batch: 16, eval_images: 16}
learner: {steps: 20, batch: 16, trunk: finetune}
bc: {steps: 20, batch: 8}
ppo: {rgb_arch: small, rgb_width: 8, cnn_dim: 32, hidden: 32, n_envs: 1, rollout: 32}   # end-to-end RL's encoders, LSTM, env processes, rollout length
rl: {frames: 64, paper_up_to: 0}   # RL frames: the row's paper_frames when <= paper_up_to (null: always), else frames
test_episodes: 3
calib_episodes: 2
max_steps: 60
