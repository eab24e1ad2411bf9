#!/usr/bin/env bash
# Harvest PPO at GPU scale on the leafless canopy (n_leaves=0, beyond the paper; the CPU
# trial in docs/harvest_ppo_experiments.md reached 99.2% there): rows osc_no_leaves and
# ppo_no_leaves of experiments/harvest_ppo_setting.sh, whose variables (TRAIN_S, EPISODES,
# TABLE, ...) apply. A CPU smoke run: TRAIN_S=120 EPISODES=8.
exec bash "$(dirname "$0")/harvest_ppo_setting.sh" no_leaves n_leaves=0
