# Where artifacts live. The cache is shared by every run (VLV_ROOT, else the current folder);
# run outputs go to Hydra's run dir (outputs/ for single runs, multirun/ for sweeps).
root: ${oc.env:VLV_ROOT,.}
cache_dir: ${paths.root}/.cache/vlv
output_dir: null          # null: Hydra's run directory
