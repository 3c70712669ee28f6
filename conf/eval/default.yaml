# ObjectGoal evaluation (vlv.evaluate): success and SPL with 90% bootstrap intervals.
defaults:
  - /schema/eval/eval@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
stop: both                 # oracle | policy | both (one run measures both settings)
tau: 0.75                  # detector score threshold of the stop criterion (supplementary S1)
d_grid: [0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]   # candidate d_c (m), chosen per class on E_train
calib_episodes: ${scale.calib_episodes}          # E_train episodes for choosing d_c (100 in the paper)
workers: 2                 # episode worker processes (spawned, one World each)
max_steps: ${scale.max_steps}
episodes: ${scale.test_episodes}
split: test
classes: [bed, chair, couch, dining_table, toilet]   # target classes evaluated (a subset drops the others' episodes)
bootstrap: 1000            # resamples for the 90% intervals
# SPL reference l: nearest_instance (the paper's: geodesic distance from the start to the nearest
# instance) | success_boundary (that less the 1 m success radius; stricter)
spl_reference: nearest_instance
seed: 0                    # bootstrap and agent seeds
step_policy: sample       # how step-level policies (BC) act: sample (their action distribution) | greedy
value_fn: learned          # learned (the learner stage) | oracle (the perfect value function, vlv.nav.oracle_values)
oracle_gamma: 0.95         # value_fn=oracle: its values are oracle_gamma ** (actions to success)
detector: learned          # learned (the detector stage) | true (detections from the true segmentation)
pictures: 2                # episodes re-run and drawn into <run>/pictures/ (trajectory, best node's panorama)
