#!/usr/bin/env bash
# The GPU checks, in one script for when a CUDA machine is lent (about 5-8 minutes on one GPU):
# the Q-learner benchmark on the GPU at 64 px (eager / channels-last / compiled), then a short
# scale=paper learner run (224 px, the paper's network, batch 16) with the projected 300K-update time.
# Each step's JSON line is also appended to $OUT/gpu_check.jsonl (or ./gpu_check.jsonl).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-python}
export PYTHONPATH="src${PYTHONPATH:+:$PYTHONPATH}" WANDB_MODE=offline VLV_TORCH_THREADS=${VLV_TORCH_THREADS:-4}
LOG="${OUT:-.}/gpu_check.jsonl"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv || true
$PY -c "import torch; assert torch.cuda.is_available(), 'no CUDA device visible to torch'; print(torch.cuda.get_device_name(0))"
$PY -m vlv.bench learn --gpu --steps 100 --rounds 2 --threads 4 --workers 4 \
    --settings eager,channels_last,channels_last+compile | tee /dev/stderr | tail -1 >> "$LOG"
$PY scripts/paper_learner_run.py --steps 300 --workers 4 | tail -1 >> "$LOG"
$PY scripts/paper_learner_run.py --steps 300 --workers 4 --compile | tail -1 >> "$LOG"
cat "$LOG"
