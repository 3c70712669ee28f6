# The default: the whole vlv_yt pipeline on a 2-core CPU in under an hour.
defaults:
  - /schema/scale/scale@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: small
image_size: 64
houses: {train: 15, test: 5, video: 85, external: 15}
interaction_frames: 6000
tours_per_house: 12
walkthrough: {videos: 85, seconds: 180, width: 160, height: 120, render_every: 45}   # ~9.8K sampled frames of V_yt; 60 s tours left VLV level with Detection Seeker
# the learners' networks (Q-network, BC): small = the narrow CPU trunk; paper = the paper's
net: {arch: small}
inverse: {steps: 800, batch: 64, trunk_layers: 3, width: 32}   # ~93% held-out accuracy, ~6 min here; ResNet-18 stages 1-3, 32 channels
latent: {steps: 800, batch: 64}        # latent actions (actions=latent): psi's budget
detector: {images: 3000, steps: 1500, batch: 32, eval_images: 300}
pretrain: {images: 10000, steps: 8000, batch: 32, eval_images: 300}    # trunk pretraining (pretrain=seg): 7-8 min on idle cores
learner: {steps: 4000, batch: 32, trunk: finetune}
bc: {steps: 1200, batch: 16}       # BC batches are 21-frame sequences (~10x the frames of a DQN batch): ~9 min here
ppo: {rgb_arch: small, rgb_width: 16, cnn_dim: 128, hidden: 128, n_envs: 2, rollout: 128}   # end-to-end RL's encoders, LSTM, env processes, rollout length
rl: {frames: 50000, paper_up_to: 100000}   # RL frames: the row's paper_frames when <= paper_up_to (null: always), else frames
test_episodes: 150
calib_episodes: 30
max_steps: 500
