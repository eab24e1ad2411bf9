#!/usr/bin/env bash
# Produces benchmarks/results/ball_balance_table.json (issue 4 item 4): trains SAC on the
# two wrist torques (the paper's agent: row `sac`) and SAC in the OSC action mode (row
# `sac_osc`), each with the ("ball_balance", "sac") preset, then evaluates both beside the
# PD baseline over 1000 episodes. Meant for one GPU (each training run about 5 minutes,
# compilation included; --eval-every 10: 4 evaluations of 256 episodes in the GPU
# preset's 40 chunks); on a CPU pass PRESET=cpu and a smaller EPISODES. Training refuses
# an existing run directory: remove $RUNS/ball_balance_sac* first, or pass another RUNS.
set -euo pipefail
EPISODES=${EPISODES:-1000}
PRESET=${PRESET:-gpu}
RUNS=${RUNS:-runs}
python -m mjx_harvest train ball_balance --algo sac --preset "$PRESET" --eval-every 10 --out "$RUNS/ball_balance_sac"
python -m mjx_harvest train ball_balance --algo sac --preset "$PRESET" --eval-every 10 --override action_mode=osc \
  --out "$RUNS/ball_balance_sac_osc"
python -m mjx_harvest eval ball_balance --policy pd_baseline=pd sac="$RUNS/ball_balance_sac" \
  sac_osc="$RUNS/ball_balance_sac_osc" --episodes "$EPISODES"
