# Goal labels from the detector. The paper: "frames with detections with score in the top 10% are
# labeled as +1": per class, r^c = 1 on the top `quantile` of the frames the detector fires on.
defaults:
  - /schema/reward/detector@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
source: detector
rule: top_detections      # top_detections (the paper's) | fixed (per-class `thresholds`) | top_frames
quantile: 0.10            # the top fraction of detections (top_frames: of all frames)
fires_at: 0.5             # a frame is a detection of c when its score is >= this (our detector's mask threshold)
# rule=fixed: the official code's Mask R-CNN score thresholds, bed / chair / couch / dining table / toilet
thresholds: [0.970, 0.974, 0.951, 0.733, 0.706]
views: [0]                # views scored (an image's score is the max over them); [0,1,2,3] for 4-view tours
