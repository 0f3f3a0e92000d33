"""Walking nested plain data (dicts, lists, tuples: a scenario's dump, a figure job's payload)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

__all__ = ["leaves"]


def leaves(value: Any) -> Iterator[Any]:
    """Every value inside ``value`` that is no dict, list or tuple (depth first, with a stack:
    no recursion limit, no key paths built)."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list | tuple):
            stack.extend(v)
        else:
            yield v
