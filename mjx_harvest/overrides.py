"""Parsing ``key=value`` config overrides given on the command line."""

import ast
from typing import Any


def parse_overrides(items: tuple[str, ...]) -> dict[str, Any]:
    """``("k_t=0.5", "null_space=false", "fruit_low_m=(0.3,-0.2,0.3)")`` -> a dict.

    Values are Python literals (numbers, tuples, strings); true/false are accepted for
    booleans. Raises ValueError naming the item when it is not ``key=value``.
    """
    overrides = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"override {item!r} is not of the form key=value (e.g. k_t=0.5)")
        lowered = text.strip().lower()
        if lowered in ("true", "false"):
            overrides[key] = lowered == "true"
            continue
        try:
            overrides[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            overrides[key] = text
    return overrides
