"""Quantities along a branch, by name, and branch sections.

A name resolves, in this order, to: a quantity a model registered (the vehicle
registers 'de', 'alpha', 'gamma', ... with their units; only for runs of that
model, ``registered=True``), a name declared in the run's constants
(parnames/unames), AUTO's own 'PERIOD' (PAR(11)), 'PAR(i)', 'U(i)' and 'L2-NORM'.
A run of a user's C file therefore never sees the vehicle's names: its 'alpha'
is whatever its constants call 'alpha'.  On a periodic branch a state gives its maximum
(which='max') or minimum (which='min') over the orbit, as AUTO's b. file does.
"""
from __future__ import annotations

from typing import Callable, Dict, NamedTuple, Optional, Sequence


__all__ = ["Quantity", "register_quantity", "quantity", "values", "label", "split_branches",
           "QUANTITIES"]


class Quantity(NamedTuple):
    """kind: 'par' | 'u' | 'measure' | 'fn'; index 0-based; value = raw * scale;
    fn(point, which) -> raw value for kind 'fn'."""
    kind: str
    index: Optional[int]
    scale: float
    label: str
    fn: Optional[Callable] = None


#: Named quantities registered by models (name -> Quantity).
QUANTITIES: Dict[str, Quantity] = {}


def register_quantity(name: str, q: Quantity) -> None:
    QUANTITIES[name] = q


def _indexed(name: str, prefix: str) -> Optional[int]:
    if name.startswith(prefix + "(") and name.endswith(")"):
        try:
            return int(name[len(prefix) + 1:-1]) - 1
        except ValueError:
            return None
    return None


def quantity(name: str, constants=None, registered: bool = True) -> Quantity:
    """The Quantity called `name` (see the module docstring for the order);
    `registered`: consider the quantities models registered (QUANTITIES)."""
    if registered and name in QUANTITIES:
        return QUANTITIES[name]
    if constants is not None:
        for key, kind in (("parnames", "par"), ("unames", "u")):
            names = constants.get(key) or {}
            for i, n in dict(names).items():
                if n == name:
                    return Quantity(kind, int(i) - 1, 1.0, name)
    if name.upper() == "PERIOD":
        return Quantity("par", 10, 1.0, "PERIOD")
    if name.upper() in ("L2-NORM", "L2NORM"):
        return Quantity("measure", None, 1.0, "L2-NORM")
    for prefix, kind in (("PAR", "par"), ("U", "u")):
        i = _indexed(name, prefix)
        if i is not None and i >= 0:
            return Quantity(kind, i, 1.0, name)
    known = (list(QUANTITIES) if registered else []) + ["PAR(i)", "U(i)", "PERIOD", "L2-NORM"]
    if constants is not None:
        for key in ("parnames", "unames"):
            known += [str(n) for n in dict(constants.get(key) or {}).values()]
    known = list(dict.fromkeys(known))
    raise KeyError(f"unknown quantity {name!r}; known: {', '.join(known)}")


def values(points: Sequence, name: str, which: str = "max", *, constants=None,
           registered: bool = True) -> "np.ndarray":
    """One quantity along a list of Points (see the module docstring)."""
    import numpy as np  # here: `import abhv_auto` stays free of numpy
    q = quantity(name, constants, registered)
    out = np.empty(len(points))
    for k, p in enumerate(points):
        if q.kind == "par":
            v = p.par[q.index]
        elif q.kind == "measure":
            v = p.measure
        elif q.kind == "fn":
            v = q.fn(p, which)
        elif p.ips == 2:
            v = p.umax[q.index] if which == "max" else p.umin[q.index]
        else:
            v = p.u[0, q.index]
        out[k] = v * q.scale
    return out


def label(name: str, constants=None) -> str:
    """The axis label of a quantity."""
    return quantity(name, constants).label


def split_branches(points: Sequence) -> list:
    """Consecutive runs of points on one branch section."""
    sections, cur = [], []
    for p in points:
        if cur and (p.new_branch or p.ibr != cur[-1].ibr or p.ips != cur[-1].ips):
            sections.append(cur)
            cur = []
        cur.append(p)
    if cur:
        sections.append(cur)
    return sections
