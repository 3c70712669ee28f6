# @package hydra
# Single runs under outputs/, sweeps under multirun/ (both git-ignored). `vlv_new_dir` creates the folder,
# or the same name with -2, -3, ... when another run took it in the same second (vlv.paths.new_dir).
run:
  dir: ${vlv_new_dir:${paths.root}/outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}}
sweep:
  dir: ${vlv_new_dir:${paths.root}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}}
  subdir: ${hydra.job.num}
job:
  chdir: false
callbacks:
  sweep_report:           # a failing sweep job is recorded and reported; the others run on
    _target_: vlv.sweep_report.SweepReport
