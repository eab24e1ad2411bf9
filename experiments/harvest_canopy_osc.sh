#!/usr/bin/env bash
# How hard is our canopy for the plain OSC, against the paper's OSC row (2% collisions)?
# Evaluates the `osc` baseline on the same EPISODES layouts (seed 0) with sparser canopies
# (beyond the paper): the four leaves moved out from the fruit, fewer leaves, and none (the
# stem and side branches only). One row per canopy in OUT; the default canopy's row is the
# osc row of benchmarks/results/harvest_observe_fruit_cpu.json (the same 128 layouts).
set -euo pipefail
EPISODES=${EPISODES:-128}
OUT=${OUT:-benchmarks/results/harvest_canopy_osc_cpu.json}
rows=(
  "leafgap_02028 leaf_gap_m=(0.2,0.28)"
  "leafgap_025035 leaf_gap_m=(0.25,0.35)"
  "leafgap_0304 leaf_gap_m=(0.3,0.4)"
  "leaves2 n_leaves=2"
  "leaves0 n_leaves=0"
)
for row in "${rows[@]}"; do
  read -r name override <<< "$row"
  python -m mjx_harvest eval harvest --policy "$name=osc" --episodes "$EPISODES" \
    --override "$override" --out "$OUT"
done
