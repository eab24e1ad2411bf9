"""Proximal policy optimisation (clipped surrogate, GAE) on the mjx_harvest env API.

``networks.py`` the Gaussian policy and value MLPs, ``losses.py`` GAE and the PPO loss,
``train.py`` the config and the ``init / rollout / update / train_step / make_train`` chain.
"""

from mjx_harvest.agents.ppo.losses import clipped_surrogate, compute_gae, ppo_loss
from mjx_harvest.agents.ppo.networks import PPONetworks, make_inference_fn, make_ppo_networks
from mjx_harvest.agents.ppo.train import (
    PPOConfig, TrainState, deterministic_inference, deterministic_policy, make_chunked, make_train, policy_params)

__all__ = [
    "PPOConfig",
    "PPONetworks",
    "TrainState",
    "deterministic_inference",
    "deterministic_policy",
    "clipped_surrogate",
    "compute_gae",
    "make_inference_fn",
    "make_ppo_networks",
    "make_train",
    "make_chunked",
    "policy_params",
    "ppo_loss",
]
