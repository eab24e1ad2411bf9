"""Soft actor-critic (Haarnoja et al. 2018, with automatic temperature) on the env API.

``networks`` (tanh-Gaussian actor, twin Q critics, inference function), ``losses`` (soft
Bellman critic loss, actor and temperature losses, Polyak update), ``replay`` (a ring
buffer that lives on the device) and ``train`` (``SACConfig``, ``init``, ``collect``,
``update``, ``train_step``, ``make_chunked``, ``make_train``).

>>> from mjx_harvest.agents.sac import SACConfig, make_train
>>> train = make_train(SACConfig().validated(total_env_steps=20_000), env)
>>> train_state, metrics = jax.jit(train)(jax.random.PRNGKey(0))
"""

from mjx_harvest.agents.sac.networks import SACNetworks, make_inference_fn, make_sac_networks
from mjx_harvest.agents.sac.train import (
    SACConfig, TrainState, deterministic_inference, deterministic_policy, make_chunked, make_train, policy_params)

__all__ = [
    "SACConfig",
    "SACNetworks",
    "TrainState",
    "deterministic_inference",
    "deterministic_policy",
    "make_inference_fn",
    "make_sac_networks",
    "make_train",
    "make_chunked",
    "policy_params",
]
