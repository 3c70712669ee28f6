# Pretrain the learners' ResNet trunk on segmentation of E_external renders (vlv.labels.pretrain), our
# stand-in for the paper's ImageNet weights; every learner on that trunk (dqn, td0, mc, strong, bc, the RL
# rows' RGB ResNet) starts from it. Width and depth follow the model (64 wide for arch=paper).
defaults:
  - /schema/pretrain/seg@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: seg
split: external           # the houses it learns from (never navigated, filmed or evaluated in)
houses: ${scale.houses.external}
images: ${scale.pretrain.images}
steps: ${scale.pretrain.steps}
batch: ${scale.pretrain.batch}
eval_images: ${scale.pretrain.eval_images}   # held-out E_test renders scored once, recorded in pretrain.json
lr: 2.0e-3
weight_decay: 1.0e-4
channels_last: true       # NHWC convolutions: 1.4-1.9x per training step on the 2-core CPU
class_weight_power: 0.5   # as the detector: cross-entropy weights ~ pixel frequency^-power ...
class_weight_cap: 5.0     # ... at most this many times the background's
room_types: false         # true: every pixel of no target also labelled with its room's type (a trunk that knows rooms)
look_at_prob: 0.7         # fraction of views aimed at a target instance
renderer: ${sim.renderer}
seed: 0                   # fixed, so every run seed shares one pretrained trunk (like ImageNet weights)
