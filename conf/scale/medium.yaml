# Ten times small's video on the same 2-core CPU: ~104K frames of V_yt (900 walkthroughs of 3 minutes,
# 10-11 per E_video house), the value learners frozen on the pretrained trunk (features computed once per
# frame) for 100K updates. Everything else is small's. Stage times: results/medium/README.md.
defaults:
  - /schema/scale/scale@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: medium
image_size: 64
houses: {train: 15, test: 5, video: 85, external: 15}
interaction_frames: 6000
tours_per_house: 12
walkthrough: {videos: 900, seconds: 180, width: 160, height: 120, render_every: 45}   # 108K sampled frames
net: {arch: small}
inverse: {steps: 800, batch: 64, trunk_layers: 3, width: 32}
latent: {steps: 800, batch: 64}
detector: {images: 3000, steps: 1500, batch: 32, eval_images: 300}
pretrain: {images: 10000, steps: 8000, batch: 32, eval_images: 300}
learner: {steps: 100000, batch: 32, trunk: frozen}   # frozen: the head trains on cached trunk features
bc: {steps: 1200, batch: 16}
ppo: {rgb_arch: small, rgb_width: 16, cnn_dim: 128, hidden: 128, n_envs: 2, rollout: 128}
rl: {frames: 50000, paper_up_to: 100000}
test_episodes: 150
calib_episodes: 30
max_steps: 500
