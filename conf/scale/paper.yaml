# The paper's sizes (supplementary S3-S4), for a GPU.
defaults:
  - /schema/scale/scale@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: paper
image_size: 224
houses: {train: 15, test: 5, video: 85, external: 30}
interaction_frames: 40000
tours_per_house: 300
walkthrough: {videos: 1387, seconds: 600, width: 320, height: 240, render_every: 3}   # the paper's 1387 videos: ~555K frames at 1.5 s
# the learners' networks (Q-network, BC): paper = ResNet-18 minus layer4, conv 64, FC 512-256-15
net: {arch: paper}
inverse: {steps: 20000, batch: 64, trunk_layers: 4, width: 64}   # the full ResNet-18
latent: {steps: 20000, batch: 64}      # latent actions (actions=latent): psi's budget
detector: {images: 20000, steps: 20000, batch: 16, eval_images: 1000}
pretrain: {images: 20000, steps: 20000, batch: 32, eval_images: 1000}   # trunk pretraining (pretrain=seg)
learner: {steps: 300000, batch: 16, trunk: finetune}
bc: {steps: 60000, batch: 16}      # 21-frame sequences per batch element
ppo: {rgb_arch: paper, rgb_width: 64, cnn_dim: 512, hidden: 512, n_envs: 8, rollout: 128}   # end-to-end RL's encoders, LSTM, env processes, rollout length
rl: {frames: null, paper_up_to: null}   # RL frames: the row's paper_frames when <= paper_up_to (null: always), else frames
test_episodes: 1075
calib_episodes: 100
max_steps: 500
