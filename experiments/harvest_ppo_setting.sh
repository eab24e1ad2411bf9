#!/usr/bin/env bash
# Harvest PPO at GPU scale in one task setting:
#   experiments/harvest_ppo_setting.sh ROW K=V ...
# trains the PPO GPU preset on seed SEED (0) under the task overrides K=V, cut at TRAIN_S
# seconds of wall clock by experiments/harvest_ppo_cut.sh, into RUNS/ppo_ROW, then evaluates
# it over EPISODES (1000) episodes of that setting as row ppo_ROW of TABLE, beside the OSC
# as row osc_ROW unless OSC=0. A CPU smoke run: TRAIN_S=120 EPISODES=8.
set -uo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 ROW K=V ... (a row name and at least one task override, e.g. no_leaves n_leaves=0)" >&2
  exit 2
fi
ROW=$1; shift
RUNS=${RUNS:-runs}
EPISODES=${EPISODES:-1000}
TABLE=${TABLE:-runs/eval/harvest_${ROW}_table.json}
bash "$(dirname "$0")/harvest_ppo_cut.sh" "$RUNS/ppo_$ROW" --seed "${SEED:-0}" --override "$@" || exit
policies=("ppo_$ROW=$RUNS/ppo_$ROW")
[ "${OSC:-1}" = 0 ] || policies=("osc_$ROW=osc" "${policies[@]}")
python -m mjx_harvest eval harvest --episodes "$EPISODES" --override "$@" --policy "${policies[@]}" --out "$TABLE"
