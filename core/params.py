"""Parameters as data: nested frozen dataclasses changed by tables of overrides.

An override table maps a field's name to its new value, or, for a field that is
itself a parameter group (a dataclass), to a table of that group's overrides:
``{"roughness": {"max": 0.04}, "min_length_px": 12.0}``. Lists become tuples.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, TypeVar

from delineate.core.errors import InvalidParameterError

__all__ = ["with_overrides"]

P = TypeVar("P")


def with_overrides(params: P, overrides: Mapping[str, Any], *, where: str = "") -> P:
    """A copy of the dataclass `params` with `overrides` applied (nested tables to nested groups).

    Raises
    ------
    InvalidParameterError
        A name that is not a field of the group (`where` prefixes the dotted
        name in the message), or a value the group's checks refuse.
    """
    if not dataclasses.is_dataclass(params) or isinstance(params, type):
        raise TypeError(f"{type(params).__name__} is not a parameter dataclass")
    names = {f.name for f in dataclasses.fields(params)}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        path = f"{where}.{key}" if where else key
        if key not in names:
            raise InvalidParameterError(f"{path} is not a parameter of {type(params).__name__}")
        current = getattr(params, key)
        if isinstance(value, Mapping):
            if not dataclasses.is_dataclass(current):
                raise InvalidParameterError(f"{path} is a single value, not a group of parameters")
            changes[key] = with_overrides(current, value, where=path)
        else:
            changes[key] = tuple(value) if isinstance(value, list) else value
    return dataclasses.replace(params, **changes)
