"""Plain records with named fields for the run path (Point, Solution, Result, ...).

Why not dataclasses: every `abhv-auto run` is a fresh process, and importing
dataclasses (it pulls in inspect, ast, dis, tokenize) plus generating the methods of
the run path's classes cost about 10 ms of a 0.1 s process - a tenth of what a user
waits for a small run, where AUTO's own driver needs about 0.1 s in all.  A record
declares ``FIELDS`` (in order) and ``DEFAULTS``; `Factory` marks a default built per
instance (a fresh list, dict or array).  It has keyword/positional construction,
``replace(**changes)`` (what dataclasses.replace did), ``fields()``, equality by
fields and a repr.
"""
from __future__ import annotations

from typing import Any, Callable, Dict, Tuple

__all__ = ["Record", "Factory"]


class Factory:
    """A default made fresh for each record: ``Factory(list)``."""
    __slots__ = ("make",)

    def __init__(self, make: Callable[[], Any]):
        self.make = make


_MISSING = object()


class Record:
    FIELDS: Tuple[str, ...] = ()
    DEFAULTS: Dict[str, Any] = {}

    def __init__(self, *args, **kwargs):
        names = self.FIELDS
        if len(args) > len(names):
            raise TypeError(f"{type(self).__name__}() takes at most {len(names)} positional "
                            f"arguments ({len(args)} given)")
        for name, value in zip(names, args):
            if name in kwargs:
                raise TypeError(f"{type(self).__name__}() got two values for {name!r}")
            kwargs[name] = value
        for name in names:
            value = kwargs.pop(name, _MISSING)
            if value is _MISSING:
                value = self.DEFAULTS.get(name, _MISSING)
                if value is _MISSING:
                    raise TypeError(f"{type(self).__name__}() needs the field {name!r}")
                if isinstance(value, Factory):
                    value = value.make()
            setattr(self, name, value)
        if kwargs:
            raise TypeError(f"{type(self).__name__}() got unknown fields {sorted(kwargs)}")

    @classmethod
    def fields(cls) -> Tuple[str, ...]:
        return cls.FIELDS

    def replace(self, **changes) -> "Record":
        """A new record of the same type with `changes` applied (the rest shared)."""
        values = {name: getattr(self, name) for name in self.FIELDS}
        values.update(changes)
        return type(self)(**values)

    def __eq__(self, other):
        if other.__class__ is not self.__class__:
            return NotImplemented
        return all(getattr(self, n) is getattr(other, n) or getattr(self, n) == getattr(other, n)
                   for n in self.FIELDS)

    __hash__ = None   # mutable, as the dataclasses they replace

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}={getattr(self, n)!r}" for n in self.FIELDS)
        return f"{type(self).__name__}({inner})"
