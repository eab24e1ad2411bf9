#!/usr/bin/env bash
# Produces benchmarks/results/ball_balance_table.json (issue 4 item 4): trains SAC on the
# two wrist torques (the paper's agent: row `sac`), SAC in the OSC action mode (row
# `sac_osc`), each with the ("ball_balance", "sac") preset, and SAC as a residual on the
# scripted pd_clear (row `sac_residual`: RESIDUAL_STEPS env steps with the settings of the
# README's residual runs), then evaluates them beside the baselines `pd` (row
# `pd_baseline`) and `pd_clear` over EPISODES episodes, each run in its own action mode.
# Meant for one GPU (the first two runs about 5 minutes each, compilation included;
# --eval-every 10: 4 evaluations of 256 episodes in the GPU preset's 40 chunks; the residual
# run about 3 minutes); on a CPU pass PRESET=cpu and smaller EPISODES and RESIDUAL_STEPS.
# Training refuses an existing run directory: remove $RUNS/ball_balance_sac* first, or
# pass another RUNS.
set -euo pipefail
EPISODES=${EPISODES:-1000}
PRESET=${PRESET:-gpu}
RUNS=${RUNS:-runs}
RESIDUAL_STEPS=${RESIDUAL_STEPS:-1024000}
python -m mjx_harvest train ball_balance --algo sac --preset "$PRESET" --eval-every 10 --out "$RUNS/ball_balance_sac"
python -m mjx_harvest train ball_balance --algo sac --preset "$PRESET" --eval-every 10 --override action_mode=osc \
  --out "$RUNS/ball_balance_sac_osc"
python -m mjx_harvest train ball_balance --algo sac --preset "$PRESET" --eval-every 2 \
  --total-env-steps "$RESIDUAL_STEPS" --override action_mode=wrist_residual \
  --config uniform_warmup=false init_alpha=0.005 bc_weight=1 --out "$RUNS/ball_balance_sac_residual"
python -m mjx_harvest eval ball_balance --policy pd_baseline=pd pd_clear sac="$RUNS/ball_balance_sac" \
  sac_osc="$RUNS/ball_balance_sac_osc" sac_residual="$RUNS/ball_balance_sac_residual" --episodes "$EPISODES" \
  --out benchmarks/results/ball_balance_table.json
