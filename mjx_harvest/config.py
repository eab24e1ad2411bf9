"""Frozen task configs with checked overrides.

A task's config is a frozen dataclass of static settings and of the default values of its
traced parameters. ``config.validated(**overrides)`` returns a copy with the overrides
applied and checked: a value of the wrong type or out of its range raises ValueError naming
the field and what it accepts.
"""

import dataclasses
from typing import Any, ClassVar, Self

import jax.numpy as jnp


def traced_defaults(params_class: type, config: Any) -> Any:
    """A ``params_class`` (a dataclass of traced parameters) whose every field is ``config``'s
    field of the same name as a float32 array."""
    names = [f.name for f in dataclasses.fields(params_class)]
    return params_class(**{n: jnp.asarray(getattr(config, n), jnp.float32) for n in names})


class ConfigError(ValueError):
    """A config field got a value it does not accept."""


def require(ok: bool, field: str, allowed: str, value: Any) -> None:
    """Raises ConfigError ``field must be <allowed>, got <value>`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"config field {field!r} must be {allowed}, got {value!r}")


def _check_type(field: str, default: Any, value: Any) -> None:
    if isinstance(default, bool):
        require(isinstance(value, bool), field, "a bool", value)
    elif isinstance(default, int):
        require(isinstance(value, int) and not isinstance(value, bool), field, "an int", value)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        require(ok, field, "a number", value)
    elif isinstance(default, tuple):
        ok = isinstance(value, (tuple, list)) and all(isinstance(v, (int, float)) for v in value)
        require(ok, field, "a sequence of numbers", value)


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """Base of task configs: override checking; subclasses add ``check`` for ranges and
    name in ``reward_fields`` the fields that only weight the reward (an evaluation scores
    every policy with the evaluated config's, whatever a policy was trained with)."""

    reward_fields: ClassVar[tuple[str, ...]] = ()

    def validated(self, **overrides: Any) -> Self:
        """A copy with ``overrides`` applied, type- and range-checked."""
        fields = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - fields)
        if unknown:
            raise ConfigError(f"{type(self).__name__} has no field {', '.join(map(repr, unknown))}; "
                              f"valid fields: {', '.join(sorted(fields))}")
        for name, value in overrides.items():
            _check_type(name, getattr(self, name), value)
        fixed = {
            k: (float(v) if isinstance(getattr(self, k), float) else v)
            for k, v in overrides.items()
        }
        fixed = {k: (tuple(v) if isinstance(v, list) else v) for k, v in fixed.items()}
        config = dataclasses.replace(self, **fixed)
        config.check()
        return config

    def check(self) -> None:
        """Raises ConfigError for a value out of range (none by default)."""
