"""The registry of tasks: ``make(name, **overrides)`` builds a registered env."""

import dataclasses
import functools
from typing import Any, Callable

from mjx_harvest.env import Env

_REGISTRY: dict[str, tuple[Callable[..., Env], Callable[[], Any]]] = {}
# Modules that register tasks on import; loaded the first time the registry is read.
_TASK_MODULES = ("mjx_harvest.envs.harvest", "mjx_harvest.envs.point_reach", "mjx_harvest.envs.ball_balance")


def register(name: str, env_class: Callable[..., Env], default_config: Callable[[], Any]):
    """Registers ``env_class(config)`` under ``name`` with a factory of its default config
    (the config class itself, whose field defaults are the task's)."""
    _REGISTRY[name] = (env_class, default_config)


def _load_tasks() -> None:
    import importlib

    for module in _TASK_MODULES:
        importlib.import_module(module)


def registered_names() -> list[str]:
    """Names of every registered task, sorted."""
    _load_tasks()
    return sorted(_REGISTRY)


def make_config(name: str, **overrides: Any) -> Any:
    """The default config of task ``name`` with ``overrides`` applied.

    Raises ValueError naming the valid tasks or config fields when one is unknown.
    """
    _load_tasks()
    if name not in _REGISTRY:
        raise ValueError(f"unknown task {name!r}; registered tasks: {', '.join(registered_names())}")
    config = _REGISTRY[name][1]()
    fields = {f.name for f in dataclasses.fields(config)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ValueError(
            f"task {name!r} has no config field {', '.join(map(repr, unknown))}; "
            f"valid fields: {', '.join(sorted(fields))}"
        )
    return config.validated(**overrides)


def make(name: str, **overrides: Any) -> Env:
    """Task ``name`` with its default config updated by ``overrides``.

    Envs never change after they are built, so one env serves every call with the same
    task and config: programs built from separate calls (a training run and a later
    evaluation) share the env's traces (``MjxEnv.mjx_step``) and its MJCF is parsed once.

    >>> env = make("harvest", null_space=False)
    """
    return _build(name, make_config(name, **overrides))


@functools.cache
def _build(name: str, config: Any) -> Env:
    return _REGISTRY[name][0](config)
