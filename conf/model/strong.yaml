# Strong supervision: regress gamma^steps from geodesic distances of labelled maps (V_syn). vlv.learn.strong
defaults:
  - /schema/model/value_learner@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.learn.strong.StrongLearner
name: strong
arch: ${scale.net.arch}   # small (CPU, narrow trunk) | paper (ResNet-18 minus layer4, conv 64, FC 512-256-15)
width: 16                 # trunk channels of the small arch (paper: 64, fixed)
views: 1                  # 4: the 360-degree ablation (4 views through a shared trunk)
fusion: early             # where 4 views join: early (before the head's conv) | late (before the FC)
lr: 1.0e-4                # Adam, betas (0.9, 0.999) (supplementary S4)
gamma: 0.99
batch_size: ${scale.learner.batch}
steps: ${scale.learner.steps}
target_sync: 1000         # unused (no bootstrapping)
tau: 0.0                  # unused (no bootstrapping)
loss: mse                 # mse (paper) | huber
channels_last: true       # NHWC layout: 1.47x samples/s on the 2-core CPU (vlv.bench learn), faster on a GPU too
compile: false            # true: torch.compile the nets for training (~20-80 s to compile; vlv.bench learn)
pretrained_path: null     # local ResNet-18 state dict (torch.load, weights_only); null: random init
trunk: ${scale.learner.trunk}   # finetune (the paper: end to end) | frozen (the trunk fixed, features computed once per frame); the scale picks
ckpt_every: 500           # steps between checkpoints/last.ckpt (resume continues the step count)
snapshots: []             # steps at which to keep the weights too: <learner>/snapshots/step_N.ckpt
num_workers: 2            # DataLoader workers over the frame store
