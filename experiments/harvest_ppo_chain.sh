#!/usr/bin/env bash
# The CPU PPO recipe of docs/harvest_ppo_experiments.md as a chain of stages:
#   experiments/harvest_ppo_chain.sh NAME SEED STAGES [FROM_RUN] [--override K=V ...]
# trains STAGES stages of 25,600 env steps each on seed SEED, the first from scratch (or
# warm-started from FROM_RUN), each later one from the stage before (--init-from, fresh
# optimiser), into RUNS/NAME_s1 ... RUNS/NAME_sSTAGES, and appends each stage's wall clock
# in seconds to RUNS/NAME.times. Arguments after the first three (and FROM_RUN) go to every
# stage's `mjx-harvest train`, e.g. --override n_leaves=1. More learner fields go in CONFIG,
# after the recipe's (the CLI refuses a second --config), e.g.
# CONFIG="update_epochs=2 learning_rate=1e-4". Each stage is exported.
set -euo pipefail
NAME=$1; SEED=$2; STAGES=$3; shift 3
RUNS=${RUNS:-runs}
FROM=""
if [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; then FROM=$1; shift; fi
mkdir -p "$RUNS"
for stage in $(seq 1 "$STAGES"); do
  out="$RUNS/${NAME}_s$stage"
  start=$(date +%s)
  python -m mjx_harvest train harvest --algo ppo --seed "$SEED" --num-envs 64 --total-env-steps 25600 \
    --config unroll_length=10 num_minibatches=4 "hidden=(256,256)" init_log_std=-1.5 ${CONFIG:-} \
    ${FROM:+--init-from "$FROM"} --out "$out" "$@"
  python -m mjx_harvest export "$out"
  echo "$out $(( $(date +%s) - start ))" >> "$RUNS/$NAME.times"
  FROM=$out
done
