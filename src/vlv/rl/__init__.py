"""End-to-end RL baselines (paper: "End-to-End RL", "Behavior Cloning+RL", supplementary S4 item 2).

- `policy`: the encoders (ResNet-18 for RGB, Habitat's 3-layer CNN for RGB or depth, the goal one-hot)
  as a stable-baselines3 features extractor; the recurrent cell is RecurrentPPO's LSTM.
- `envs`: `vlv/ObjectNav-v0` wrappers (move-only actions, episode success/SPL) and vector envs.
- `ppo`: `train_ppo` / `train_ppo_stage` with sb3-contrib's RecurrentPPO, curves to the run's loggers.
- `bc_init`: initialise the policy's encoders from a behaviour cloning checkpoint.
- `agent`: `PPOAgent` (reset/act for the evaluation loop) and its picklable factory.
"""
