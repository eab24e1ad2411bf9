#!/usr/bin/env bash
# The two-stage harvest PPO curriculum on the soft reading (end_on_collision=false
# leaves_collide=false; README, "Leaves that block without colliding"), at GPU scale:
#   experiments/harvest_soft_curriculum.sh RUN_A RUN_B [train options for both stages]
# stage A: the PPO GPU preset blind, at the paper's r_c, cut at TA seconds (250) into RUN_A;
# stage B: --init-from RUN_A at r_c=RC (20) with observe_obstacles=SIGHT (true: the networks
# widened with zero weights on the canopy's inputs), cut at TB seconds (230) into RUN_B. Both
# by experiments/harvest_ppo_cut.sh, compilation included, seed SEED (0). Stage A is trained
# only where RUN_A holds no policy yet, so that one stage A serves several stage Bs: e.g.
# SIGHT=false with the same TB, the blind control of a sight stage.
set -uo pipefail
RUN_A=$1; RUN_B=$2; shift 2
here=$(dirname "$0")
soft=(end_on_collision=false leaves_collide=false)
if [ ! -f "$RUN_A/policy.jaxexport" ]; then
  TRAIN_S=${TA:-250} bash "$here/harvest_ppo_cut.sh" "$RUN_A" --seed "${SEED:-0}" --override "${soft[@]}" "$@" || exit
fi
TRAIN_S=${TB:-230} bash "$here/harvest_ppo_cut.sh" "$RUN_B" --seed "${SEED:-0}" --init-from "$RUN_A" \
  --override "${soft[@]}" "r_c=${RC:-20}" "observe_obstacles=${SIGHT:-true}" "$@"
