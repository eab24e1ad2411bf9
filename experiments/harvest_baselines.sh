#!/usr/bin/env bash
# Produces benchmarks/results/harvest_table.json (baseline rows) and harvest_speed.json, as
# in issue 2: 1000 episodes per baseline, and the speed table at batch 1k to 64k. Meant for
# a GPU; on a CPU pass a smaller EPISODES and BATCHES.
set -euo pipefail
EPISODES=${EPISODES:-1000}
BATCHES=${BATCHES:-"1024 4096 16384 65536"}
python -m mjx_harvest eval harvest --policy osc gravity --episodes "$EPISODES" \
  --out benchmarks/results/harvest_table.json
# shellcheck disable=SC2086
python benchmarks/harvest_speed.py --batches $BATCHES
