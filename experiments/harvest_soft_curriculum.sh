#!/usr/bin/env bash
# The two-stage harvest PPO curriculum on the soft reading (end_on_collision=false
# leaves_collide=false; README, "Leaves that block without colliding"), at GPU scale:
#   experiments/harvest_soft_curriculum.sh RUN_A RUN_B [train options for both stages]
# stage A: the PPO GPU preset blind, at the paper's r_c, cut at TA seconds (250) into RUN_A;
# stage B: --init-from RUN_A at r_c=RC (20) with observe_obstacles=SIGHT (true: the networks
# widened with zero weights on the canopy's inputs) and the task overrides B_OVERRIDES (none;
# e.g. "k_e=0.07", a dearer joule), cut at TB seconds (230) into RUN_B. A_OVERRIDES (none)
# are stage A's own task overrides, e.g. "observe_stem=true" to see the stem's axis from the
# start; stage B must then name them too (B_OVERRIDES), as a warm start does not drop an
# input its source saw. Both
# by experiments/harvest_ppo_cut.sh, compilation included, seed SEED (0). Stage A is trained
# only where RUN_A holds no policy yet, so that one stage A serves several stage Bs: e.g.
# SIGHT=false with the same TB, the blind control of a sight stage.
# Sight changes the observation's size, so stage B's programs are not stage A's: while stage
# A trains, a second process compiles them into the compilation cache (`train
# --compile-only`, log in RUN_B/compile_ahead.log), and stage B, started once that has
# ended, loads them. PRECOMPILE=auto (the default) does so where SIGHT=true; true: also for
# a blind stage B whose B_OVERRIDES change the programs (a static field such as
# observe_time); false: never. The blind stage B at other reward weights shares stage A's
# programs (r_c and k_e are traced) and needs none. The last line says how long the whole
# took, waits included.
# SCORE=FILE then scores stage B's policy on the soft reading over EPISODES (1000) layouts
# of seed LAYOUT_SEED (0, the published tables' layouts) into the results JSON FILE, as row
# RUN_B's name and, with the late posture nudge (std 0.15 on tau_null from 3 s on), as
# NAME_nudged, both in one eval (--alone-too); its training row counts both stages.
set -uo pipefail
RUN_A=$1; RUN_B=$2; shift 2
here=$(dirname "$0")
soft=(end_on_collision=false leaves_collide=false)
stage_b=("$RUN_B" --seed "${SEED:-0}" --init-from "$RUN_A" \
  --override "${soft[@]}" "r_c=${RC:-20}" "observe_obstacles=${SIGHT:-true}" ${B_OVERRIDES:-} "$@")
ahead=
if [ ! -f "$RUN_A/policy.jaxexport" ]; then
  precompile=${PRECOMPILE:-auto}
  [ "$precompile" = auto ] && precompile=${SIGHT:-true}
  if [ "$precompile" = true ]; then
    mkdir -p "$RUN_B"
    XLA_PYTHON_CLIENT_PREALLOCATE=false bash "$here/harvest_ppo_cut.sh" "${stage_b[@]}" --compile-only \
      > "$RUN_B/compile_ahead.log" 2>&1 &
    ahead=$!
  fi
  TRAIN_S=${TA:-250} bash "$here/harvest_ppo_cut.sh" "$RUN_A" --seed "${SEED:-0}" \
    --override "${soft[@]}" ${A_OVERRIDES:-} "$@" \
    || { status=$?; [ -n "$ahead" ] && kill "$ahead"; exit "$status"; }
fi
if [ -n "$ahead" ] && ! wait "$ahead"; then
  echo "compiling stage B ahead failed (RUN_B/compile_ahead.log): stage B compiles its programs itself"
fi
TRAIN_S=${TB:-230} bash "$here/harvest_ppo_cut.sh" "${stage_b[@]}"
status=$?
echo "the curriculum took ${SECONDS} s from its start to stage B's end (waits included)"
if [ "$status" -eq 0 ] && [ -n "${SCORE:-}" ]; then
  name=$(basename "$RUN_B")
  score=(python -m mjx_harvest eval harvest --episodes "${EPISODES:-1000}" --seed "${LAYOUT_SEED:-0}"
         --override "${soft[@]}" --out "$SCORE")
  "${score[@]}" --policy "$name=$RUN_B" --nudge-std 0.15 --nudge-after-s 3 --nudge-dims null --alone-too
  status=$?
fi
exit "$status"
