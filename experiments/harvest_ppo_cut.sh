#!/usr/bin/env bash
# One harvest PPO run at GPU scale, cut at a wall-clock budget:
#   experiments/harvest_ppo_cut.sh RUN_DIR [train options, e.g. --override n_leaves=0]
# trains the PPO GPU preset (total env steps set past what TRAIN_S seconds reach, so the
# budget ends it) with `--time-limit-s TRAIN_S` (the osc_rl_ppo row's 380 s by default,
# compilation included): it stops after the chunk past which one more would end beyond
# the budget, then evaluates, checkpoints, exports and plots as at a finished run's end.
# TOTAL (2048000) sets the total env steps, e.g. to an earlier cut run's count, to match
# it on another card (the preset has no schedule over the total).
# Its exit status is this script's.
set -uo pipefail
RUN_DIR=$1; shift
TRAIN_S=${TRAIN_S:-380}
python -m mjx_harvest train harvest --algo ppo --total-env-steps "${TOTAL:-2048000}" --eval-every 1 \
  --time-limit-s "$TRAIN_S" --out "$RUN_DIR" "$@"
