"""Model providers: where `run()` gets its equations when no user file is given.

The engine knows only AUTO-style user files.  A package that generates its own
models (the ABHV vehicle) registers a provider here: a callable that takes
ndim=, asan=, kernel=, extra_cflags= and its own keywords (e.g. params=) and
returns a loaded `Equations`.  The engine then never imports the vehicle, so
imports point down the layers only.
"""
from __future__ import annotations

from typing import Callable, Dict, Optional

from .errors import AbhvAutoError

__all__ = ["register_provider", "get_provider", "provider_names"]

_PROVIDERS: Dict[str, Callable] = {}


def register_provider(name: str, loader: Callable) -> None:
    """Make `loader` the provider for e='NAME' (and e='NAME_*'); the first one
    registered is the default for runs without any equations file."""
    _PROVIDERS[name] = loader


def provider_names() -> list:
    return list(_PROVIDERS)


def get_provider(name: Optional[str] = None) -> Callable:
    """The provider `name` (None: the default)."""
    if not _PROVIDERS:
        raise AbhvAutoError("no equations file given and no generated model is available: "
                            "pass an AUTO-style C file (-e FILE.c or equations=)")
    if name is None:
        return next(iter(_PROVIDERS.values()))
    try:
        return _PROVIDERS[name]
    except KeyError:
        raise AbhvAutoError(f"no model provider {name!r}; known: {', '.join(_PROVIDERS)}") from None
