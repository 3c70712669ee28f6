# V_yt: ingest any folder of videos (mp4, avi, mov, mkv, webm; recursive): one frame every
# `sample_every_s` seconds, centre-cropped and resized to scale.image_size, filtered. Each run of
# consecutive kept samples (>= 2 frames) is stored as its own video (<file>-s000, -s001, ...), so no
# transition spans a dropped frame (a dropped near-duplicate does not end a run).
defaults:
  - /schema/dataset/yt@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: yt
video_dir: null              # null = the walkthrough corpus (conf/dataset/walkthrough.yaml), built on demand
sample_every_s: 1.5          # paper: one frame every 1.5 s
extensions: [mp4, avi, mov, mkv, webm]
min_frames: 2                # files storing fewer frames (over all their segments) are skipped
filters:
  dark_threshold: 20.0       # mean grey level (0-255) below which a frame is dropped
  blur_threshold: 10.0       # variance of the Laplacian (at analysis_size px) below which it is dropped
  duplicate_threshold: 1.5   # mean abs grey difference to the previous kept frame (32x32 thumbnails)
  person_threshold: 0.5      # person score (person_detector or person_weights) at which a frame is dropped
  analysis_size: 160
person_detector: null        # 'package.module:function' returning a person score for an RGB frame
# Optional keys, absent here so that default stage keys stay as they are (add them with +):
#   +dataset.store_dir=DIR   learn from a store `python -m vlv.data.ingest` (or vlv.data.sources.fetch) made
#   +dataset.codec=jpeg      compressed frame store (+dataset.quality=90); the default is raw uint8
#   +dataset.workers=2       decoding processes (default 1; each file in its own worker, so a crash skips it)
#   +dataset.filters.person_weights=PATH    drop frames with people: COCO Mask R-CNN state dict
#                            (torchvision maskrcnn_resnet50_fpn); +dataset.filters.person_min_size=800
#   +dataset.filters.outdoor_weights=PATH   drop outdoor frames: Places365 ResNet-18 (365-way head), when
#                            the outdoor categories' softmax mass >= +dataset.filters.outdoor_threshold=0.5
#   (weights files are keyed by sha256; in `python -m vlv.data.ingest` write filters.outdoor_weights=PATH)
