# Our detector D (vlv.labels.detector): a semantic-segmentation net trained on renders of E_external (our
# stand-in for COCO: houses no experiment navigates, films or evaluates in) with the simulator's true masks; per class score = mean of the top `score_topk` pixel probabilities, instances =
# connected components of the confident arg-max map.
defaults:
  - /schema/detector/ours@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.labels.detector.train_detector
name: ours
arch: unet                # unet (small, ours, torchvision BasicBlocks) | lraspp (torchvision LR-ASPP MobileNetV3)
width: 12                 # unet: channels of the first stage
depth: 3                  # unet: encoder stages
stem_stride: 2            # unet: 2 halves the cost of every stage; logits are upsampled to full size
channels_last: true       # NHWC convolutions: 1.4-1.9x per training step on the 2-core CPU
lr: 2.0e-3
weight_decay: 1.0e-4
class_weight_power: 0.5   # cross-entropy weights ~ pixel frequency^-power (rare classes count more)
class_weight_cap: 5.0     # ... at most this many times the background's weight
images: ${scale.detector.images}
steps: ${scale.detector.steps}
batch: ${scale.detector.batch}
split: external           # the houses it learns from (external: the COCO stand-in; train: E_train)
houses: ${scale.houses.external}
image_size: ${scale.image_size}
look_at_prob: 0.7         # fraction of training views aimed at a target instance
score_topk: 0.01          # fraction of pixels averaged for an image's class score
mask_threshold: 0.5       # pixel probability for instance masks
min_area: 0.003           # smallest instance, as a fraction of the image
eval_images: ${scale.detector.eval_images}   # held-out E_test renders for evaluate_detector
renderer: ${sim.renderer}
seed: ${seed}
