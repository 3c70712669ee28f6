# End-to-end RL: sb3-contrib RecurrentPPO on vlv/ObjectNav-v0 (vlv.rl). Paper: "End-to-End RL", supp. S4 item 2.
# Each conf/experiment/rl_*.yaml / bc_rl_*.yaml sets the sensors, encoders, reward, houses and budget.
name: ppo
sensors: rgbd             # rgbd | rgb | depth
rgb_encoder: resnet       # resnet (ResNet-18) | 3cnn (Habitat's 3-layer CNN); depth always uses the 3cnn
rgb_arch: ${model.sizes.${scale.name}.rgb_arch}     # paper: ResNet-18 widths; small: rgb_width channels first
rgb_width: ${model.sizes.${scale.name}.rgb_width}
rgb_layers: 4             # ResNet-18 stages kept (4: the whole conv part; BC's trunk has 3)
cnn_dim: ${model.sizes.${scale.name}.cnn_dim}       # output of each 3-layer CNN (Habitat: 512)
features_dim: ${model.sizes.${scale.name}.hidden}   # fused [rgb, depth, goal one-hot] -> Linear+ReLU
lstm_hidden: ${model.sizes.${scale.name}.hidden}    # RecurrentPPO's LSTM (the supplementary's recurrent cell)
pretrained_path: null     # local ImageNet ResNet-18 state dict for the RGB encoder; null: random init
init: null                # null | bc: initialise the encoder from the BC checkpoint (BC+RL rows)
# network sizes per scale (the method is the same at every scale)
sizes:
  tiny: {rgb_arch: small, rgb_width: 8, cnn_dim: 32, hidden: 32, n_envs: 1, rollout: 32}
  small: {rgb_arch: small, rgb_width: 16, cnn_dim: 128, hidden: 128, n_envs: 2, rollout: 128}
  paper: {rgb_arch: paper, rgb_width: 64, cnn_dim: 512, hidden: 512, n_envs: 8, rollout: 128}
# task
env_splits: [train]       # houses trained in: [train] (E_train) or [train, video] (E_train + E_video)
reward: dense             # sparse (success bonus) | dense (geodesic progress + slack + success bonus)
success_reward: 2.5       # Habitat's success bonus
slack: -0.01              # per-step reward of the dense reward
allow_stop: false         # false: oracle-stop training (3 move actions, episode ends on arrival)
max_steps: ${scale.max_steps}
# frame budget (env steps) per scale; each experiment sets its own
budget: {tiny: 64, small: 50000, paper: 10000000}
frames: ${model.budget.${scale.name}}
n_envs: ${model.sizes.${scale.name}.n_envs}          # environment processes (1: in-process)
# PPO (Habitat's baseline values)
lr: 2.5e-4
n_steps: ${model.sizes.${scale.name}.rollout}       # steps per env per rollout (Habitat: 128)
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
