"""How ``aecnav plugins --options`` names a settings field's type: allowed values and ranges included.

``Literal["a", "b"]`` reads ``'a' | 'b'``, ``Optional[str]`` reads ``str | null``, a tuple of
strings ``list of str``, and a bounded number ``float, >= 0, <= 1``. Imports only the standard library.
"""

from __future__ import annotations

import types
import typing
from typing import Any

_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="), ("multiple_of", "multiple of"))


def _name(annotation: Any) -> str:
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if annotation is type(None):
        return "null"
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        named = [_name(a) for a in args if a is not type(None)]
        return " | ".join(named + (["null"] if type(None) in args else []))
    if origin in (tuple, list, set, frozenset):
        items = [a for a in args if a is not Ellipsis]
        inner = " | ".join(dict.fromkeys(_name(a) for a in items)) if items else "any"
        return f"list of {inner}"
    if origin is dict:
        return f"mapping of {_name(args[0])} to {_name(args[1])}" if len(args) == 2 else "mapping"
    return getattr(annotation, "__name__", None) or str(annotation).replace("typing.", "")


def type_name(annotation: Any, metadata: Any = ()) -> str:
    """The type as a user reads it, with the bounds found in pydantic's field ``metadata``."""
    bounds = []
    for item in metadata or ():
        for attr, sign in _BOUNDS:
            value = getattr(item, attr, None)
            if value is not None:
                bounds.append(f"{sign} {value:g}" if isinstance(value, float) else f"{sign} {value}")
    return ", ".join([_name(annotation), *bounds])
