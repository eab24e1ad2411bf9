#!/usr/bin/env bash
# The blind/seeing A/B of harvest PPO at GPU scale (README, "The agent is blind to the
# canopy"): the PPO GPU preset with the paper's observation (row ppo_blind) and with
# observe_obstacles=true (row ppo_sees), each cut at TRAIN_S seconds of wall clock
# by experiments/harvest_ppo_cut.sh, then both evaluated over 1000 episodes on the same
# layouts. ROWS=ppo_sees trains only the seeing run, to fit one 600 s call: its
# 1000 episodes are the same layouts as the osc_rl_ppo row of harvest_table.json.
set -uo pipefail
RUNS=${RUNS:-runs}
TABLE=${TABLE:-runs/eval/harvest_sight_table.json}
ROWS=${ROWS:-ppo_blind ppo_sees}
policies=()
for row in $ROWS; do
  case $row in
    ppo_blind) sight=false ;;
    ppo_sees) sight=true ;;
    *) echo "ROWS: unknown row '$row'; choose from ppo_blind ppo_sees" >&2; exit 2 ;;
  esac
  bash "$(dirname "$0")/harvest_ppo_cut.sh" "$RUNS/$row" --override "observe_obstacles=$sight" || exit
  policies+=("$row=$RUNS/$row")
done
python -m mjx_harvest eval harvest --episodes 1000 --policy "${policies[@]}" --out "$TABLE"
