#!/usr/bin/env bash
# One harvest PPO run at GPU scale, cut at a wall-clock budget, then exported:
#   experiments/harvest_ppo_cut.sh RUN_DIR [train options, e.g. --override n_leaves=0]
# trains the PPO GPU preset (total env steps set past what TRAIN_S seconds reach, so the
# cut ends it) for TRAIN_S seconds of wall clock, compilation included (the osc_rl_ppo
# row's 380 s by default). A cut run keeps its last chunk's checkpoint; export writes its
# policy, and its exit status is this script's.
set -uo pipefail
RUN_DIR=$1; shift
TRAIN_S=${TRAIN_S:-380}
timeout -s INT -k 20 "$TRAIN_S" python -m mjx_harvest train harvest --algo ppo --total-env-steps 2048000 \
  --eval-every 1 --out "$RUN_DIR" "$@"
python -m mjx_harvest export "$RUN_DIR"
