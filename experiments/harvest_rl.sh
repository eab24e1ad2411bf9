#!/usr/bin/env bash
# Trains the paper's OSC + RL (SAC on x_desired and tau_null) and OSC + RL without tau_null
# on harvest with the GPU preset, then evaluates both over 1000 episodes into
# benchmarks/results/harvest_table.json (rows osc_rl, osc_rl_no_null, with their training).
set -euo pipefail
RUNS=${RUNS:-runs}
EPISODES=${EPISODES:-1000}
python -m mjx_harvest train harvest --algo sac --out "$RUNS/osc_rl"
python -m mjx_harvest train harvest --algo sac --override null_space=false --out "$RUNS/osc_rl_no_null"
python -m mjx_harvest eval harvest --episodes "$EPISODES" \
  --policy "osc_rl=$RUNS/osc_rl" "osc_rl_no_null=$RUNS/osc_rl_no_null"
