# End-to-end RL: sb3-contrib RecurrentPPO on vlv/ObjectNav-v0 (vlv.rl). Paper: "End-to-End RL", supp. S4 item 2.
# Each conf/experiment/rl_*.yaml / bc_rl_*.yaml sets the sensors, encoders, reward, houses and budget.
defaults:
  - /schema/model/ppo@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.rl.ppo.build_model
name: ppo
sensors: rgbd             # rgbd | rgb | depth
rgb_encoder: resnet       # resnet (ResNet-18) | 3cnn (Habitat's 3-layer CNN); depth always uses the 3cnn
rgb_arch: ${scale.ppo.rgb_arch}     # paper: ResNet-18 widths; small: rgb_width channels first
rgb_width: ${scale.ppo.rgb_width}
rgb_layers: 4             # ResNet-18 stages kept (4: the whole conv part; BC's trunk has 3)
cnn_dim: ${scale.ppo.cnn_dim}       # output of each 3-layer CNN (Habitat: 512)
features_dim: ${scale.ppo.hidden}   # fused [rgb, depth, goal one-hot] -> Linear+ReLU
lstm_hidden: ${scale.ppo.hidden}    # RecurrentPPO's LSTM (the supplementary's recurrent cell)
pretrained_path: null     # local ImageNet ResNet-18 state dict for the RGB encoder; null: random init
init: null                # null | bc: initialise the encoder from the BC checkpoint (BC+RL rows)
# task
env_splits: [train]       # houses trained in: [train] (E_train) or [train, video] (E_train + E_video)
reward: dense             # sparse (success bonus) | dense (geodesic progress + slack + success bonus)
success_reward: 2.5       # Habitat's success bonus
slack: -0.01              # per-step reward of the dense reward
allow_stop: false         # false: oracle-stop training (3 move actions, episode ends on arrival)
max_steps: ${scale.max_steps}
# frame budget (env steps): each experiment sets the paper's (paper_frames); scale.rl says how much of it runs
paper_frames: 10000000
frames: ${vlv_rl_frames:${model.paper_frames},${scale.rl.frames},${scale.rl.paper_up_to}}
n_envs: ${scale.ppo.n_envs}          # environment processes (1: in-process)
# PPO (Habitat's baseline values)
lr: 2.5e-4
n_steps: ${scale.ppo.rollout}       # steps per env per rollout (Habitat: 128)
n_minibatches: 2
n_epochs: 4
gamma: 0.99
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.01
vf_coef: 0.5
max_grad_norm: 0.5
device: auto              # auto: cuda when present
deterministic: false      # evaluation: sample actions (as Habitat's evaluation) or take the argmax
