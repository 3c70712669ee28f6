# Inverse model psi (vlv.labels.inverse): a ResNet-18 trunk applied to I_t and I_t+1 (shared weights),
# feature maps stacked on channels, 2 conv + 2 FC layers, 3-way cross-entropy on the true action.
# The scale group sets scale.inverse.{trunk_layers,width}; the paper's net is trunk_layers=4, width=64.
defaults:
  - /schema/inverse/inverse@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
trunk_layers: ${scale.inverse.trunk_layers}   # ResNet-18 stages used (1..4)
width: ${scale.inverse.width}                # channels of the first stage (ResNet-18: 64)
conv_channels: 128        # the two conv layers after stacking
fc_hidden: 256            # the first FC layer (the second gives the 3 logits)
pool: 4                   # feature maps are pooled to pool x pool before the FC layers
lr: 1.0e-3
weight_decay: 1.0e-4
channels_last: false      # true: NHWC convolutions, 1.2x per training step on the 2-core CPU but no faster as a stage
pretrained_path: null     # local torchvision resnet18 state dict for the trunk (needs width=64)
steps: ${scale.inverse.steps}
batch: ${scale.inverse.batch}
val_fraction: 0.1         # held-out fraction of the interaction videos (whole episodes, not frames)
val_every_n_epochs: 5
view: 0                   # the front view
num_workers: 0
seed: ${seed}
