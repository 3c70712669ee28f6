# Where artifacts live. The cache is shared by every run; run outputs go under Hydra's run dir.
root: ${oc.env:VLV_ROOT,${hydra:runtime.cwd}}
cache_dir: ${paths.root}/.cache/vlv
output_dir: ${hydra:runtime.output_dir}
