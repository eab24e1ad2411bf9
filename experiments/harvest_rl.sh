#!/usr/bin/env bash
# Produces the learned rows of benchmarks/results/harvest_table.json (issue 3 item 6): the
# paper's OSC + RL (x_desired and tau_null) and OSC + RL without tau_null, each trained with
# SAC (rows osc_rl, osc_rl_no_null) and with PPO (rows osc_rl_ppo, osc_rl_no_null_ppo), the
# platform's presets, then all four evaluated over 1000 episodes with their training.
# Meant for one GPU (each run within 10 minutes, compilation included).
set -euo pipefail
RUNS=${RUNS:-runs}
EPISODES=${EPISODES:-1000}
for algo in sac ppo; do
  suffix=$([ "$algo" = sac ] || echo "_$algo")
  python -m mjx_harvest train harvest --algo "$algo" --eval-every 2 --out "$RUNS/osc_rl$suffix"
  python -m mjx_harvest train harvest --algo "$algo" --eval-every 2 --override null_space=false \
    --out "$RUNS/osc_rl_no_null$suffix"
done
python -m mjx_harvest eval harvest --episodes "$EPISODES" \
  --policy "osc_rl=$RUNS/osc_rl" "osc_rl_no_null=$RUNS/osc_rl_no_null" \
  "osc_rl_ppo=$RUNS/osc_rl_ppo" "osc_rl_no_null_ppo=$RUNS/osc_rl_no_null_ppo" \
  --out benchmarks/results/harvest_table.json
