# Learners start from random weights (the paper's networks start from ImageNet: pretrain=seg, the default).
name: none
