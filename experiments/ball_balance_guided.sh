#!/usr/bin/env bash
# Guided SAC on ball_balance at GPU scale (README, "Does plain SAC find the pass when shown
# it?"): the ("ball_balance", "sac") GPU preset on the wrist torques with GUIDE_ENVS of its
# 1024 envs following pd_clear all run and the actor pulled toward the buffer's actions
# (BC_WEIGHT), within TRAIN_S seconds of wall clock (`--time-limit-s`: the issue's 5
# minutes by default, compilation included; a run the budget stops ends at a chunk,
# exported), then evaluated over EPISODES episodes beside pd_clear. A CPU smoke run:
# PRESET=cpu GUIDE_ENVS=8 TRAIN_S=240 EPISODES=4.
set -uo pipefail
PRESET=${PRESET:-gpu}
RUNS=${RUNS:-runs}
TRAIN_S=${TRAIN_S:-300}
GUIDE_ENVS=${GUIDE_ENVS:-256}
BC_WEIGHT=${BC_WEIGHT:-1}
EPISODES=${EPISODES:-1000}
TABLE=${TABLE:-runs/eval/ball_balance_guided_table.json}
python -m mjx_harvest train ball_balance --algo sac --preset "$PRESET" --eval-every 5 --time-limit-s "$TRAIN_S" \
  --config "guide_envs=$GUIDE_ENVS" "bc_weight=$BC_WEIGHT" --out "$RUNS/ball_balance_sac_guided" || exit
python -m mjx_harvest eval ball_balance --episodes "$EPISODES" --policy pd_clear \
  "sac_guided=$RUNS/ball_balance_sac_guided" --out "$TABLE"
