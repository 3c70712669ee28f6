# Every stage in seconds: what the test suite runs.
name: tiny
image_size: 48
houses: {train: 2, test: 1, video: 3}   # houses used from each split
interaction_frames: 300
tours_per_house: 3
walkthrough: {videos: 2, seconds: 20}
inverse: {steps: 60, batch: 32}
detector: {images: 120, steps: 60, batch: 16}
learner: {steps: 80, batch: 16}
test_episodes: 6
calib_episodes: 4
max_steps: 120
