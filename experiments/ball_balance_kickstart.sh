#!/usr/bin/env bash
# Kickstarted SAC on ball_balance at GPU scale (README, "Kickstarted SAC"), the run that
# gives issue 4's GPU row: the ("ball_balance", "sac") GPU preset with the paper's Adam 1e-4
# and batch 128, the actor pulled toward pd_clear's action at the states it visits
# (bc_target=guide bc_weight=300, n_step=25), within TRAIN_S seconds of wall clock
# (`--time-limit-s`: the issue's 5 minutes by default, compilation included; a run the
# budget stops ends at a chunk, exported), then evaluated over EPISODES episodes in TABLE:
# row sac_kickstart plays the policy of the chunk whose own 256-episode evaluation (other
# layouts than the table's) scored highest, policy_best.jaxexport, and row
# sac_kickstart_last the last chunk's. A CPU smoke run: PRESET=cpu TRAIN_S=240 EPISODES=4.
set -uo pipefail
PRESET=${PRESET:-gpu}
RUNS=${RUNS:-runs}
TRAIN_S=${TRAIN_S:-300}
EPISODES=${EPISODES:-1000}
TABLE=${TABLE:-benchmarks/results/ball_balance_table.json}
python -m mjx_harvest train ball_balance --algo sac --preset "$PRESET" --eval-every 5 --time-limit-s "$TRAIN_S" \
  --config n_step=25 bc_target=guide bc_weight=300 uniform_warmup=false init_alpha=0.005 learning_rate=1e-4 \
  batch_size=128 --out "$RUNS/ball_balance_sac_kickstart" || exit
python -m mjx_harvest eval ball_balance --episodes "$EPISODES" \
  --policy "sac_kickstart=$RUNS/ball_balance_sac_kickstart/policy_best.jaxexport" \
  "sac_kickstart_last=$RUNS/ball_balance_sac_kickstart" --out "$TABLE"
