# vlv: one run is one row of a table. Pick the row with +experiment=NAME (conf/experiment/).
# Every group below is sweepable: python -m vlv.train -m +experiment=vlv_syn ablation=base,pano360
defaults:
  - sim: default          # world generator and renderer
  - scale: small          # sizes (tiny | small | medium | paper), and the trunk mode they afford
  - paths: default        # cache, outputs
  - dataset: yt           # which videos the value function learns from
  - inverse: default      # the inverse model psi that pseudo-labels actions
  - detector: ours        # the object detector D (ours, or coco_maskrcnn from a local weights file)
  - reward: detector      # how frames are labelled with goals
  - model: dqn            # the value learner (or bc)
  - nav: vlv              # navigation weights (l1, l2, l3)
  - eval: default         # ObjectGoal evaluation
  - pretrain: seg         # trunk init: seg (pretrained on E_external segmentation, the ImageNet stand-in) or none
  - ablation: none        # Table S6 toggles; after the groups it modifies
  - logger: wandb         # wandb (offline by default) + csv
  - trainer: default      # Lightning Trainer arguments
  - hydra: default        # run and sweep directories
  - _self_

seed: 0
torch_threads: null       # N: every stage, learners included, uses N torch threads; null: one per core, learners VLV_TORCH_THREADS (default 1)
experiment_name: default  # set by each conf/experiment file; groups runs in W&B and vlv.compare
# The row this run is: each conf/experiment file sets its label (row), table (table1 | s6 | branching) and
# place (order), and the paper's active-frame figure, reward and supervision columns (vlv.compare.rows)
table: {name: table1, order: 1000, row: "${experiment_name}", paper_frames: "-", reward: "-", other: "-"}
# Stages to run; vlv.train resolves and caches their inputs (world -> data -> labels -> learner -> eval).
stages: [data, inverse, detector, labels, learner, calibrate, evaluate]
# Stages to build in a second process from the start, beside this run (vlv.pipeline.prefetch): those that
# need no other stage, e.g. [pretrain, detector], which a cold run would otherwise build after the videos.
# Same artifacts either way. It pays where cores are spare: on 2 cores a cold vlv_yt took 32.4 min with
# [inverse, pretrain], slower than one stage at a time (each torch stage ran at half speed or less).
prefetch: []
# Stages to build afresh although cached, e.g. rebuild=[learner]: the old artifact is quarantined, not deleted.
rebuild: []
