# Walkthrough corpus: E_video houses filmed like a person with a phone, written as .mp4 files (the
# YouTube stand-in that dataset=yt ingests). The true camera path goes to <name>.traj.json sidecars,
# for analysis only.
defaults:
  - /schema/dataset/walkthrough@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
name: walkthrough
split: video
n_houses: ${scale.houses.video}
videos: ${scale.walkthrough.videos}        # video k films house k mod n_houses
seconds: ${scale.walkthrough.seconds}      # length of each video
fps: 30                                    # container frame rate
# a new image every `render_every` frames, repeated in between: rendering is the cost, and 45 renders
# just the frames ingestion samples (one per 1.5 s at 30 fps; a divisor of 45 works too, other values
# are refused; the runs in results/ up to 4bc49d2 rendered every 9). Sizes, so the scale sets them.
render_every: ${scale.walkthrough.render_every}
width: ${scale.walkthrough.width}
height: ${scale.walkthrough.height}
seed: 0
workers: 2
videographer:
  speed: [0.5, 1.2]            # m/s walking
  height: [1.4, 1.7]           # m camera height (per video)
  hfov: [70.0, 100.0]          # degrees (per video; the robot has 90)
  pitch_deg: [-10.0, 0.0]      # base pitch, negative looks down (per video)
  pitch_jitter_deg: 2.0
  roll_jitter_deg: 1.5
  bob_m: 0.015                 # walking bob
  turn_rate_deg: 100.0         # max turn rate while walking
  pan_rate_deg: [20.0, 45.0]   # slow pans when showing a room
  pan_deg: [60.0, 300.0]
  pause_s: [0.5, 2.0]
  pause_prob: 0.6
