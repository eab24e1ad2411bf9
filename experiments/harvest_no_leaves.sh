#!/usr/bin/env bash
# Harvest PPO at GPU scale on the leafless canopy (n_leaves=0, beyond the paper; the CPU
# trial in docs/harvest_ppo_experiments.md reached 99.2% there): the PPO GPU preset cut at
# TRAIN_S seconds of wall clock, compilation included (the osc_rl_ppo row's 380 s by
# default), then it and the OSC evaluated over EPISODES leafless episodes as rows
# ppo_no_leaves and osc_no_leaves of TABLE. A cut run keeps its last chunk's checkpoint;
# export writes its policy. A CPU smoke run: TRAIN_S=120 EPISODES=8.
set -uo pipefail
RUNS=${RUNS:-runs}
TRAIN_S=${TRAIN_S:-380}
EPISODES=${EPISODES:-1000}
TABLE=${TABLE:-runs/eval/harvest_no_leaves_table.json}
timeout -s INT -k 20 "$TRAIN_S" python -m mjx_harvest train harvest --algo ppo --total-env-steps 2048000 \
  --eval-every 1 --override n_leaves=0 --out "$RUNS/ppo_no_leaves"
python -m mjx_harvest export "$RUNS/ppo_no_leaves" || exit
python -m mjx_harvest eval harvest --episodes "$EPISODES" --override n_leaves=0 \
  --policy osc_no_leaves=osc "ppo_no_leaves=$RUNS/ppo_no_leaves" --out "$TABLE"
