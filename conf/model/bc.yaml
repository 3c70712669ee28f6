# Behaviour cloning (BCO(0)) on pseudo-labelled video segments that reach a detection. vlv.learn.bc
defaults:
  - /schema/model/bc@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.learn.bc.BCLearner
name: bc
arch: ${scale.net.arch}   # CNN trunk per frame (small | paper), pooled, + class one-hot -> recurrent core
width: 16
views: 1
lr: 1.0e-3
batch_size: ${scale.bc.batch}    # sequences of bc_horizon (+1) frames
steps: ${scale.bc.steps}
bc_horizon: 20            # frames before each detection onset used as one demonstration
hidden: 128               # recurrent core width
rnn: gru                  # gru (the paper's CNN+GRU) | lstm (RecurrentPPO's cell: BC + RL starts from all of it)
with_stop: true           # label the detection frame itself with STOP
pretrained_path: null
ckpt_every: 500
snapshots: []             # steps at which to keep the weights too: <learner>/snapshots/step_N.ckpt
num_workers: 2
