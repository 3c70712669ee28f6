# @package hydra
# Single runs under outputs/, sweeps under multirun/ (both git-ignored).
run:
  dir: ${paths.root}/outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
sweep:
  dir: ${paths.root}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
callbacks:
  sweep_report:           # a failing sweep job is recorded and reported; the others run on
    _target_: vlv.sweep_report.SweepReport
