#!/usr/bin/env bash
# The blind/seeing A/B of harvest PPO at GPU scale (README, "The agent is blind to the
# canopy"): the PPO GPU preset with the paper's observation (row ppo_blind), with
# observe_obstacles=true (row ppo_sees) and with that sight read by a deep-sets torso (row
# ppo_sets: --config set_width=64, agents/set_encoder.py), each cut at TRAIN_S seconds of
# wall clock by experiments/harvest_ppo_cut.sh, then all evaluated over 1000 episodes on
# the same layouts. ROWS=ppo_sees (or ppo_sets) trains only that run, to fit one 600 s
# call: its 1000 episodes are the same layouts as the osc_rl_ppo row of harvest_table.json.
set -uo pipefail
RUNS=${RUNS:-runs}
TABLE=${TABLE:-runs/eval/harvest_sight_table.json}
ROWS=${ROWS:-ppo_blind ppo_sees ppo_sets}
policies=()
for row in $ROWS; do
  encoder=()
  case $row in
    ppo_blind) sight=false ;;
    ppo_sees) sight=true ;;
    ppo_sets) sight=true; encoder=(--config set_width=64) ;;
    *) echo "ROWS: unknown row '$row'; choose from ppo_blind ppo_sees ppo_sets" >&2; exit 2 ;;
  esac
  bash "$(dirname "$0")/harvest_ppo_cut.sh" "$RUNS/$row" --override "observe_obstacles=$sight" "${encoder[@]}" || exit
  policies+=("$row=$RUNS/$row")
done
python -m mjx_harvest eval harvest --episodes 1000 --policy "${policies[@]}" --out "$TABLE"
