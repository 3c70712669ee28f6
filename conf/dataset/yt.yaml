# V_yt: ingest any folder of videos (mp4, avi, mov, mkv, webm; recursive): one frame every
# `sample_every_s` seconds, centre-cropped and resized to scale.image_size, filtered.
name: yt
video_dir: null              # null = the walkthrough corpus (conf/dataset/walkthrough.yaml), built on demand
sample_every_s: 1.5          # paper: one frame every 1.5 s
extensions: [mp4, avi, mov, mkv, webm]
min_frames: 2                # videos keeping fewer frames are skipped
filters:
  dark_threshold: 20.0       # mean grey level (0-255) below which a frame is dropped
  blur_threshold: 10.0       # variance of the Laplacian (at analysis_size px) below which it is dropped
  duplicate_threshold: 1.5   # mean abs grey difference to the previous kept frame (32x32 thumbnails)
  person_threshold: 0.5      # score at which the person detector drops a frame
  analysis_size: 160
person_detector: null        # 'package.module:function' returning a person score for an RGB frame
# Optional keys, absent here so that default stage keys stay as they are (add them with +):
#   +dataset.store_dir=DIR   learn from a store `python -m vlv.data.ingest` (or vlv.data.fetch) made
#   +dataset.codec=jpeg      compressed frame store (+dataset.quality=90); the default is raw uint8
#   +dataset.workers=2       decoding processes (default 1; each file in its own worker, so a crash skips it)
