"""The learners ``mjx-harvest train --algo`` knows, behind one interface.

Each is a config class (a ``TaskConfig``: checked overrides), ``make_chunked(config, env)``
(the run in chunks, ``agents.chunks.Chunked``), ``deterministic_policy(config, env, state)``
(``obs [..., obs] -> action [..., act]``, observation normalisation folded in), the same
split into ``deterministic_inference(config, env)`` (``(params, obs) -> action``) and
``policy_params(config, state)`` (its ``params``: weights and observation statistics), so
that one compiled program plays every policy of one architecture, and ``learned_fields``,
the train state's fields a warm start copies from another run (networks, temperature,
observation statistics; not optimisers, buffers or env states).
"""

from typing import Any, Callable, NamedTuple

from mjx_harvest.agents import ppo, sac
from mjx_harvest.agents.chunks import Chunked
from mjx_harvest.env import Env


class Algorithm(NamedTuple):
    """A learner as the training loop and the exporter see it."""

    config_class: type
    make_chunked: Callable[[Any, Env], Chunked]
    deterministic_policy: Callable[[Any, Env, Any], Callable]
    deterministic_inference: Callable[[Any, Env], Callable]
    policy_params: Callable[[Any, Any], Any]
    learned_fields: tuple[str, ...]


ALGORITHMS = {
    "sac": Algorithm(sac.SACConfig, sac.make_chunked, sac.deterministic_policy, sac.deterministic_inference,
                     sac.policy_params,
                     ("actor_params", "critic_params", "target_critic_params", "log_alpha", "obs_stats")),
    "ppo": Algorithm(ppo.PPOConfig, ppo.make_chunked, ppo.deterministic_policy, ppo.deterministic_inference,
                     lambda _, train_state: ppo.policy_params(train_state), ("params", "obs_stats")),
}


def get_algorithm(name: str) -> Algorithm:
    """The learner called ``name``; ValueError naming the valid ones otherwise."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; choose from {', '.join(ALGORITHMS)}")
    return ALGORITHMS[name]
