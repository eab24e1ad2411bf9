#!/usr/bin/env bash
# Harvest PPO at GPU scale on the leafless canopy (n_leaves=0, beyond the paper; the CPU
# trial in docs/harvest_ppo_experiments.md reached 99.2% there): the PPO GPU preset cut at
# TRAIN_S seconds of wall clock by experiments/harvest_ppo_cut.sh, then it and the OSC
# evaluated over EPISODES leafless episodes as rows ppo_no_leaves and osc_no_leaves of
# TABLE. A CPU smoke run: TRAIN_S=120 EPISODES=8.
set -uo pipefail
RUNS=${RUNS:-runs}
EPISODES=${EPISODES:-1000}
TABLE=${TABLE:-runs/eval/harvest_no_leaves_table.json}
bash "$(dirname "$0")/harvest_ppo_cut.sh" "$RUNS/ppo_no_leaves" --override n_leaves=0 || exit
python -m mjx_harvest eval harvest --episodes "$EPISODES" --override n_leaves=0 \
  --policy osc_no_leaves=osc "ppo_no_leaves=$RUNS/ppo_no_leaves" --out "$TABLE"
