#!/bin/bash
# Train the four Table II ablations with the shipped full model's configuration and budget
# (configs/agents/{navigate,exploit}_shipped.toml: 300k DDQN steps for pi_n, 1.2M A2C steps for
# pi_r), then ship them to weights/ablations/<variant>/ where the adaptive-<variant> methods look.
# A finished sub-policy is not trained again; a killed one resumes from its last checkpoint.
# Run from anywhere: scripts/train_ablations.sh  (about 40 min on a quiet 2-core machine)
set -euo pipefail
cd "$(dirname "$0")/.."
for v in no_m no_V binary_V no_LSTM; do
  for task in navigate exploit; do
    run=runs/ablations/$v/$task
    if [ ! -f "$run/$task.json" ]; then
      .venv/bin/aoisearch train "$task" --config "configs/agents/${task}_shipped.toml" \
        --ablation "$v" --out "$run" --resume --no-progress > "runs/ablations/$v.$task.log" 2>&1
    fi
    mkdir -p "weights/ablations/$v"
    cp "$run/$task.safetensors" "$run/$task.json" "weights/ablations/$v/"
  done
done
