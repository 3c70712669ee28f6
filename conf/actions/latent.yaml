# Latent actions from the videos alone (LAQ, Chang, Gupta and Gupta, ICLR 2022; vlv.labels.latent): a forward
# model with K codes, each a warp of the pooled frame, trained best-of-K on the videos' consecutive frames; a
# transition's action is its best-predicting code. No interaction, no inverse model: the `latent` stage
# replaces `interaction` and `inverse`, the Q-network gets a head per latent used, f(I, c) = max over them.
defaults:
  - /schema/actions/latent@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
source: latent
k: 8                      # latent codes; those no transition uses are dropped (the Q-net's heads: the rest)
target_size: 16           # the frame is average-pooled to this many px a side; each code warps it
eps: 0.05                 # relaxed best-of-K: the share of the loss on every code's error, not only the best's
restart_every: 100        # steps between restarts of the least useful code (in the first 80% of training)
restart_ratio: 0.5        # ... when its use is below this times the largest summed error of a code
init_noise: 1.0           # noise on the warps' logits at the start (they start near the copy)
lr: 1.0e-2                # Adam
steps: ${scale.latent.steps}   # sizes: the scale's
batch: ${scale.latent.batch}
view: 0                   # the front view
num_workers: 0
eval_pairs: 4000          # pairs of the store the stage measures code use (and, on V_syn, the refinement) on
seed: ${seed}
