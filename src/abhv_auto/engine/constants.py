"""AUTO-07p constants: the key table, validation, defaults and effective values.

``Constants`` keeps the values the user set, typed and validated (``coerce``), and
answers AUTO's default for everything else; parameter and state names resolve as AUTO
resolves them (parnames/unames, then AUTO's own 'PERIOD' = PAR(11)).  ``effective()``
gives the values the kernel actually runs with (AUTO's INIT adjustments).  The
point-type codes (``ty_code``/``ty_name``) live here too, so that SP/STOP/TY/IRS and
the result classes share one table.  Reading constants files (keyword, old positional
and mixed style) is constfile.py; ``parse_constants`` is importable from here too.
"""
from __future__ import annotations

import copy as _copy
import io as _io
import math
import numbers
import os
import re
import sys
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

from .errors import ConstantsError

# --------------------------------------------------------------------------
# point types (AUTO_FORMATS 5(e))

_BASE_NAMES = {0: "", 1: "BP", 2: "LP", 3: "HB", 4: "RG", -4: "UZ", 5: "LP",
               6: "BP", 7: "PD", 8: "TR", 9: "EP", -9: "MX"}
# Codes with their own letters; they win over mod(ITP, 10).
_SPECIAL_NAMES = {-21: "BT", -31: "BT", -22: "CP", -32: "GH", -13: "ZH", -23: "ZH",
                  -33: "ZH", -25: "R1", -55: "R1", -85: "R1", -76: "R2", -86: "R2",
                  -87: "R3", -88: "R4", 33: "HH", 28: "LPD", 78: "LPD", 23: "LTR", 83: "LTR",
                  77: "PTR", 87: "PTR", 88: "TTR"}
_NAME_CODES = {"": 0, "BP": 1, "LP": 2, "HB": 3, "RG": 4, "UZ": -4, "PD": 7, "TR": 8,
               "EP": 9, "MX": -9}
for _code, _name in _SPECIAL_NAMES.items():
    # the first code listed in 5(e) is the canonical one
    _NAME_CODES.setdefault(_name, _code)


#: Parameter names AUTO-07p resolves by itself (after the user's parnames, before
#: reading the name as a number): only the period of periodic problems, case-sensitive.
BUILTIN_PAR_NAMES: Dict[str, int] = {"PERIOD": 11}

#: AUTO's maximum number of parameters (NPARX): the length of PAR and of dfdp's columns.
NPARX = 36

#: The kernel's integers are C ints: every integer constant stays below 2**31.
INT_MAX = 2**31 - 1
#: The widest parameter index AUTO's files hold: ICP entries are I5 fields in
#: s. records (and labels I5 after the I4 TY in b. rows), so 9999.
MAX_INDEX = 9999
#: Deepest bracket nesting a constants value may have (AUTO's are 2 deep).
MAX_NESTING = 8
#: Largest repeat count r in an old-style list-directed 'r*c'.
MAX_REPEAT = 10000


def fortran_mod(a: int, b: int) -> int:
    """Fortran MOD: the result has the sign of ``a`` (mod(-24, 10) = -4)."""
    r = abs(a) % abs(b)
    return -r if a < 0 else r


def ty_name(itp: int) -> str:
    """Letters of an ITP code: 2 -> 'LP', -24 -> 'UZ', -32 -> 'GH', 4 -> 'RG', 0 -> ''."""
    itp = int(itp)
    if itp in _SPECIAL_NAMES:
        return _SPECIAL_NAMES[itp]
    return _BASE_NAMES.get(fortran_mod(itp, 10), "")


def ty_code(name: str, *, periodic: bool = False) -> int:
    """ITP base code of a type name ('LP' -> 2, or 5 with ``periodic``; 'UZ' -> -4)."""
    key = name.strip().upper()
    if key not in _NAME_CODES:
        raise ConstantsError(f"Unknown point type {name!r}")
    if periodic and key in ("LP", "BP"):
        return 5 if key == "LP" else 6
    return _NAME_CODES[key]


_SPEC_RE = re.compile(r"^([A-Za-z]{2,3}?)(\d*)$")


def parse_spec(text: str) -> Tuple[int, int]:
    """An SP/STOP/IRS entry: 'LP0' -> (2, 0), 'HB3' -> (3, 3), 'UZ3' -> (-4, 3).

    Without a count ('LP') the count is -1: detection on, no stop.
    """
    m = _SPEC_RE.match(text.strip())
    if not m or m.group(1).upper() not in _NAME_CODES:
        raise ConstantsError(f"bad point specification {text!r}")
    return ty_code(m.group(1)), (int(m.group(2)) if m.group(2) else -1)


# --------------------------------------------------------------------------
# numbers

_INT_RE = re.compile(r"^[+-]?\d+$")
_FORTRAN_EXP_RE = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))([+-]\d+)$")


def parse_number(text: str) -> float:
    """A float in Python or Fortran notation: '1.0D+00', '-1.7976+308', '1.0-100'.

    Raises ValueError if ``text`` is not a number.
    """
    s = text.strip()
    try:
        return float(s)
    except ValueError:
        pass
    t = s.replace("D", "E").replace("d", "e")
    try:
        return float(t)
    except ValueError:
        pass
    m = _FORTRAN_EXP_RE.match(t)  # exponent without its letter (|exp| > 99)
    if m:
        return float(m.group(1) + "E" + m.group(2))
    raise ValueError(f"not a number: {text!r}")


# --------------------------------------------------------------------------
# the key table

HUGE = 0.99995 * sys.float_info.max

# kind of each key; the order is AUTO's
_KINDS: Dict[str, str] = {
    "e": "str", "s": "str", "dat": "str", "sv": "str",
    "unames": "names", "parnames": "names", "U": "udict", "PAR": "pdict",
    "NDIM": "int", "IPS": "int", "IRS": "irs", "ILP": "int", "ICP": "icp",
    "NTST": "int", "NCOL": "int", "IAD": "int", "ISP": "int", "ISW": "int",
    "IPLT": "int", "NBC": "int", "NINT": "int", "NMX": "int",
    "RL0": "float", "RL1": "float", "A0": "float", "A1": "float",
    "NPR": "int", "MXBF": "int", "IIS": "int", "IID": "int", "ITMX": "int",
    "ITNW": "int", "NWTN": "int", "JAC": "int",
    "EPSL": "float", "EPSU": "float", "EPSS": "float",
    "DS": "float", "DSMIN": "float", "DSMAX": "float", "IADS": "int", "NPAR": "int",
    "THL": "pdict", "THU": "udict", "UZR": "uzdict", "UZSTOP": "uzdict",
    "SP": "specs", "STOP": "specs", "IBR": "int", "LAB": "int", "TY": "str",
    "NUNSTAB": "int", "NSTAB": "int", "IEQUIB": "int", "ITWIST": "int",
    "ISTART": "int", "IREV": "ints", "IFIXED": "ints", "IPSI": "ints",
}
KEYS: Tuple[str, ...] = tuple(_KINDS)


def did_you_mean(word: str, choices) -> str:
    """' (did you mean DSMAX?)' for a near miss of one of `choices` (the same word in
    another case first, then difflib's closest), else ''."""
    choices = [str(c) for c in choices]
    text = str(word)
    for c in choices:
        if c.upper() == text.upper() and c != text:
            return f" (did you mean {c}?)"
    import difflib   # only on this error path
    upper = {c.upper(): c for c in choices}
    close = difflib.get_close_matches(text.upper(), list(upper), n=1, cutoff=0.6)
    return f" (did you mean {upper[close[0]]}?)" if close else ""


def unknown_key(key: str, *, line: Optional[int] = None,
                path: Optional[str] = None) -> "ConstantsError":
    """The error of a key that is no AUTO constant, with the nearest one suggested."""
    return ConstantsError(f"Unknown AUTO constant {key}{did_you_mean(key, KEYS)}", key=key,
                          line=line, path=path)

DEFAULTS: Dict[str, Any] = {
    "e": "", "s": "", "dat": "", "sv": "", "unames": {}, "parnames": {}, "U": {}, "PAR": {},
    "NDIM": 2, "IPS": 1, "IRS": 0, "ILP": 1, "ICP": [1], "NTST": 20, "NCOL": 4,
    "IAD": 3, "ISP": 2, "ISW": 1, "IPLT": 0, "NBC": 0, "NINT": 0, "NMX": 0,
    "RL0": -HUGE, "RL1": HUGE, "A0": -HUGE, "A1": HUGE, "NPR": 0, "MXBF": 10,
    "IIS": 3, "IID": 2, "ITMX": 9, "ITNW": 5, "NWTN": 3, "JAC": 0,
    "EPSL": 1e-7, "EPSU": 1e-7, "EPSS": 1e-5, "DS": 0.01, "DSMIN": 0.005,
    "DSMAX": 0.1, "IADS": 1, "NPAR": 36, "THL": {}, "THU": {}, "UZR": {},
    "UZSTOP": {}, "SP": [], "STOP": [], "IBR": 0, "LAB": 0, "TY": "",
    "NUNSTAB": -1, "NSTAB": -1, "IEQUIB": 1, "ITWIST": 0, "ISTART": 5,
    "IREV": [], "IFIXED": [], "IPSI": [],
}

IPS_VALUES = frozenset({0, 1, -1, 2, -2, 4, 5, 7, 9, 11, 12, 14, 15, 16, 17})
# problem types whose solutions are single points (AE records, U(i) columns)
AE_IPS = frozenset({0, 1, -1, 5, 11, -2})
# problem types for which PAR(11) is the period
PERIODIC_IPS = frozenset({2, 9, 12, 15})

_RANGES: Dict[str, Tuple[Optional[int], Optional[int]]] = {
    "NDIM": (1, None), "ILP": (0, 1), "NTST": (0, None), "NCOL": (2, 7), "IAD": (0, None),
    "ISP": (0, 4), "ISW": (-3, 3), "NBC": (0, None), "NINT": (0, None), "NMX": (0, None),
    "NPR": (0, None), "IIS": (0, 3), "IID": (0, 5), "ITMX": (0, None), "ITNW": (0, None),
    "NWTN": (0, None), "JAC": (-1, 1), "IADS": (0, None), "NPAR": (1, None),
    "IBR": (0, None), "LAB": (0, None),
}
# NTST/NCOL of a collocation run; an algebraic run (AE_IPS) ignores them, as AUTO does, so
# NTST = 0 and NCOL = 0 (the "no mesh" of an IPS 0/1 file) pass coerce and are refused
# only where IPS needs a mesh (_check_cross)
_MESH_RANGES = {"NTST": (1, None), "NCOL": (2, 7)}
_PAR_INDEXED = ("ICP", "THL", "UZR", "UZSTOP", "PAR")
_U_INDEXED = ("THU", "U")

PathOrText = Union[str, os.PathLike]


# --------------------------------------------------------------------------
# coercion and validation of one value

def _is_int(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _is_real(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _as_int(v: Any) -> Optional[int]:
    if _is_int(v):
        return int(v)
    if _is_real(v) and float(v).is_integer():
        return int(v)
    return None


def _index_item(v: Any) -> Union[int, str, None]:
    """A parameter/state index as written: an int, or a name (str)."""
    i = _as_int(v)
    if i is not None:
        return i
    if isinstance(v, str) and v.strip():
        return v.strip()
    return None


def coerce(key: str, value: Any, *, line: Optional[int] = None,
           path: Optional[str] = None) -> Any:
    """Check one constant and return it in its canonical Python type.

    Raises ConstantsError naming the key (and line/path when given).
    """
    if key not in _KINDS:
        raise unknown_key(key, line=line, path=path)
    kind = _KINDS[key]

    def bad(why: str) -> ConstantsError:
        return ConstantsError(f"bad value {value!r} for {key} ({why})",
                              key=key, line=line, path=path)

    if kind == "int":
        v = _as_int(value)
        if v is None:
            raise bad("expected an integer")
        if abs(v) > INT_MAX:
            raise bad(f"must be below 2**31 = {INT_MAX + 1}")
        lo, hi = _RANGES.get(key, (None, None))
        if key == "NCOL" and v == 0:
            return v
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise bad("must be " + (f"{lo}..{hi}" if hi is not None else f">= {lo}"))
        if key == "IPS" and v not in IPS_VALUES:
            raise bad("IPS must be one of " + ", ".join(map(str, sorted(IPS_VALUES))))
        if key == "ISW" and v == 0:
            raise bad("ISW must be +-1, +-2 or +-3")
        return v
    if kind == "float":
        if not _is_real(value) or isinstance(value, str):
            raise bad("expected a number")
        try:
            v = float(value)
        except OverflowError:
            raise bad("expected a finite number") from None
        if not math.isfinite(v):
            raise bad("expected a finite number")
        if key in ("EPSL", "EPSU", "EPSS") and not v > 0:
            raise bad("must be > 0")
        if key in ("DSMIN", "DSMAX") and v < 0:
            raise bad("must be >= 0")
        return v
    if kind == "str":
        if isinstance(value, str):
            if key == "TY" and value.strip():
                m = _SPEC_RE.match(value.strip())
                if not m or m.group(1).upper() not in _NAME_CODES:
                    raise bad("expected a type such as 'HB'")
            return value
        if _is_real(value):
            return str(value)
        raise bad("expected a string")
    if kind == "irs":
        v = _as_int(value)
        if v is None and isinstance(value, str) and _INT_RE.match(value.strip()):
            v = int(value.strip())
        if v is not None:
            if abs(v) > INT_MAX:
                raise bad(f"must be below 2**31 = {INT_MAX + 1}")
            return v
        if isinstance(value, str):
            s = value.strip()
            m = _SPEC_RE.match(s)
            if m and m.group(1).upper() in _NAME_CODES:
                if m.group(2) and int(m.group(2)) == 0:
                    raise bad("a type's count starts at 1: 'HB1' is the first HB")
                if m.group(2) and int(m.group(2)) > INT_MAX:
                    raise bad(f"the count must be below 2**31 = {INT_MAX + 1}")
                return s
        raise bad("expected a label, -n or a type such as 'HB2'")
    if kind == "icp":
        items = value if isinstance(value, (list, tuple)) else [value]
        out = []
        for item in items:
            v = _index_item(item)
            if v is None or (isinstance(v, int) and v < 1):
                raise bad("expected parameter indices >= 1 or names")
            if isinstance(v, int) and v > MAX_INDEX:
                raise bad(f"parameter indices go up to {MAX_INDEX} (the width of AUTO's "
                          f"ICP fields in s. files)")
            out.append(v)
        if not out:
            raise bad("at least one continuation parameter is needed")
        return out
    if kind in ("pdict", "udict", "uzdict"):
        if isinstance(value, (list, tuple)) and kind != "uzdict":
            # AUTO also accepts [[i, v], ...]
            try:
                value = {k: v for k, v in value}
            except (TypeError, ValueError):
                raise bad("expected {index: value}") from None
        if not isinstance(value, dict):
            raise bad("expected {index: value}")
        out = {}
        for k, v in value.items():
            kk = _index_item(k)
            if kk is None:
                raise bad(f"bad index {k!r}")
            # UZR/UZSTOP allow a negative index (stop there); nothing allows 0
            if isinstance(kk, int) and (kk == 0 or (kk < 0 and kind != "uzdict")):
                raise bad(f"bad index {k!r}")
            limit = INT_MAX if kind == "udict" else MAX_INDEX
            if isinstance(kk, int) and abs(kk) > limit:
                raise bad(f"index {k!r} is beyond {limit}"
                          + (" (the width of AUTO's parameter fields)" if limit == MAX_INDEX
                             else ""))
            if kind == "uzdict" and isinstance(v, (list, tuple)):
                if not v or not all(_is_real(x) and math.isfinite(float(x)) for x in v):
                    raise bad(f"expected finite numbers for index {k!r}")
                out[kk] = [float(x) for x in v]
            elif _is_real(v):
                if not math.isfinite(float(v)):
                    raise bad(f"expected a finite number for index {k!r}")
                out[kk] = float(v)
            else:
                raise bad(f"expected a number for index {k!r}")
        return out
    if kind == "names":
        if not isinstance(value, dict):
            raise bad("expected {index: 'name'}")
        out = {}
        for k, v in value.items():
            kk = _as_int(k)
            if kk is None or kk < 1 or kk > INT_MAX or not isinstance(v, str) or not v.strip():
                raise bad(f"bad entry {k!r}: {v!r}")
            out[kk] = v.strip()
        return out
    if kind == "specs":
        items = [value] if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            raise bad("expected a list such as ['LP0', 'HB3']")
        for item in items:
            if not isinstance(item, str):
                raise bad("expected strings such as 'HB3'")
            try:
                _, count = parse_spec(item)
            except ConstantsError:
                raise bad(f"bad entry {item!r}") from None
            if count > INT_MAX:
                raise bad(f"the count in {item!r} must be below 2**31 = {INT_MAX + 1}")
        return [s.strip() for s in items]
    # ints
    items = value if isinstance(value, (list, tuple)) else [value]
    out = []
    for item in items:
        v = _as_int(item)
        if v is None:
            raise bad("expected integers")
        if abs(v) > INT_MAX:
            raise bad(f"integers must be below 2**31 = {INT_MAX + 1}")
        out.append(v)
    return out


# --------------------------------------------------------------------------
# the Constants mapping

class Constants:
    """AUTO constants: the values the user set, with AUTO's defaults behind them.

    Iteration, ``len``, ``in``, ``keys()``/``items()`` cover the user-set keys
    only (in the order they were set).  ``c[key]`` and ``c.get(key)`` return
    the user value or AUTO's default; unknown keys raise ConstantsError.
    ``c[key] = v`` validates.  ``c1 == c2`` compares the user-set values.
    """

    def __init__(self, values: Optional[Dict[str, Any]] = None, *,
                 path: Optional[str] = None, lines: Optional[Dict[str, int]] = None):
        self.path = None if path is None else str(path)
        self._values: Dict[str, Any] = {}
        self._lines: Dict[str, int] = {}
        lines = lines or {}
        for key, value in (values or {}).items():
            self._values[key] = coerce(key, value, line=lines.get(key), path=self.path)
            if key in lines:
                self._lines[key] = lines[key]
        self._check_cross()

    # -- mapping protocol over user keys
    def __getitem__(self, key: str) -> Any:
        """The value of `key`: the user's, else AUTO's default (see `get`)."""
        return self.get(key)

    def get(self, key: str) -> Any:
        """The user's value, or AUTO's default when the key was not set."""
        if key not in _KINDS:
            raise unknown_key(key)
        if key in self._values:
            return _copy.deepcopy(self._values[key])
        return _copy.deepcopy(DEFAULTS[key])

    def __setitem__(self, key: str, value: Any) -> None:
        new = coerce(key, value)
        old = self._values.get(key, _MISSING)
        self._values[key] = new
        self._lines.pop(key, None)
        try:
            self._check_cross()
        except ConstantsError:
            if old is _MISSING:
                del self._values[key]
            else:
                self._values[key] = old
            raise

    def __delitem__(self, key: str) -> None:
        del self._values[key]
        self._lines.pop(key, None)

    def __contains__(self, key: object) -> bool:
        return key in self._values

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._values))

    def __len__(self) -> int:
        return len(self._values)

    def keys(self):
        """The keys the user set (not the defaulted ones)."""
        return self._values.keys()

    def items(self):
        """(key, copy of value) for the keys the user set."""
        return [(k, _copy.deepcopy(v)) for k, v in self._values.items()]

    def values(self):
        """Copies of the values the user set."""
        return [_copy.deepcopy(v) for v in self._values.values()]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Constants):
            return NotImplemented
        return self._values == other._values

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"Constants({inner})"

    @property
    def user_keys(self) -> List[str]:
        """The keys the user set, in order."""
        return list(self._values)

    def line_of(self, key: str) -> Optional[int]:
        """The line a key was read from (None if set from Python or not set)."""
        return self._lines.get(key)

    def copy(self, **overrides: Any) -> "Constants":
        """A deep copy, with ``overrides`` set (validated) on top."""
        new = Constants.__new__(Constants)
        new.path = self.path
        new._values = _copy.deepcopy(self._values)
        new._lines = dict(self._lines)
        for key, value in overrides.items():
            new[key] = value
        return new

    # -- names and indices
    def par_index(self, name_or_int: Union[int, str], *, key: Optional[str] = None) -> int:
        """PAR index of an int, 'PAR(3)', '3', a ``parnames`` name or AUTO's own
        'PERIOD' (= 11; a parnames entry of that name wins, as in AUTO)."""
        return self._index(name_or_int, self.get("parnames"), "PAR", "parameter", key,
                           builtin=BUILTIN_PAR_NAMES)

    def u_index(self, name_or_int: Union[int, str], *, key: Optional[str] = None) -> int:
        """State index of an int, 'U(2)', '2' or a ``unames`` name."""
        return self._index(name_or_int, self.get("unames"), "U", "state", key)

    def _index(self, v: Union[int, str], names: Dict[int, str], prefix: str,
               what: str, key: Optional[str], builtin: Optional[Dict[str, int]] = None) -> int:
        i = _as_int(v)
        if i is not None:
            return i
        if isinstance(v, str):
            s = v.strip()
            if _INT_RE.match(s):
                return int(s)
            m = re.match(r"^" + prefix + r"\((\d+)\)$", s)
            if m:
                return int(m.group(1))
            for idx, nm in names.items():
                if nm == s:
                    return idx
            if builtin and s in builtin:
                return builtin[s]
        where = f" in {key}" if key else ""
        hint = did_you_mean(v, list(names.values()) + list(builtin or ())) \
            if isinstance(v, str) else ""
        raise ConstantsError(f"Unknown {what} name {v!r}{where}{hint}", key=key,
                             line=self._lines.get(key) if key else None, path=self.path)

    def resolved(self, key: str) -> Any:
        """``key``'s value with integer indices.

        ICP -> list[int]; THL/THU/PAR/U -> {int: float}; UZR/UZSTOP ->
        {int: float or [float]} (a UZR name written '-name' gives a negative
        index, i.e. stop there); other keys -> ``get(key)``.
        """
        value = self.get(key)
        if key == "ICP":
            return [self.par_index(v, key=key) for v in value]
        if key in ("THL", "PAR"):
            return {self.par_index(k, key=key): v for k, v in value.items()}
        if key in _U_INDEXED:
            return {self.u_index(k, key=key): v for k, v in value.items()}
        if key in ("UZR", "UZSTOP"):
            out = {}
            for k, v in value.items():
                if isinstance(k, str) and k.startswith("-") and not _INT_RE.match(k) \
                        and k not in self.get("parnames").values():
                    out[-self.par_index(k[1:], key=key)] = v
                else:
                    out[self.par_index(k, key=key)] = v
            return out
        return value

    def _check_cross(self) -> None:
        """Checks that involve several keys: names, IPLT's range, and NTST/NCOL's range
        where IPS makes them matter (a collocation run; AUTO ignores them for IPS 0/1)."""
        if self.get("IPS") not in AE_IPS:
            for key, (lo, hi) in _MESH_RANGES.items():
                v = self.get(key)
                if v < lo or (hi is not None and v > hi):
                    span = f"{lo}..{hi}" if hi is not None else f">= {lo}"
                    raise ConstantsError(
                        f"bad value {v} for {key} (must be {span} for IPS = {self.get('IPS')})",
                        key=key, line=self._lines.get(key), path=self.path)
        for key in _PAR_INDEXED + _U_INDEXED:
            if key in self._values:
                self.resolved(key)
        if "IPLT" in self._values:
            ndim = self.get("NDIM")
            iplt = self._values["IPLT"]
            if not -ndim <= iplt <= 3 * ndim:
                raise ConstantsError(f"bad value {iplt} for IPLT (must be {-ndim}..{3 * ndim})",
                                     key="IPLT", line=self._lines.get("IPLT"), path=self.path)

    # -- writing
    def to_text(self) -> str:
        """Keyword-style text of the user-set keys; ``parse_constants`` reads it back."""
        return "".join(f"{k} = {_py_text(v)}\n" for k, v in self._values.items())

    def write(self, path_or_file: Union[PathOrText, _io.TextIOBase]) -> None:
        """Write ``to_text()`` to a path or an open text file."""
        text = self.to_text()
        if hasattr(path_or_file, "write"):
            path_or_file.write(text)
        else:
            with open(path_or_file, "w") as f:
                f.write(text)


_MISSING = object()


def _py_text(v: Any) -> str:
    """Constants-file text of a value (floats by repr, so they round-trip)."""
    if isinstance(v, str):
        q = '"' if "'" in v else "'"
        return q + v + q
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_py_text(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_py_text(k)}: {_py_text(x)}" for k, x in v.items()) + "}"
    return str(v)


# --------------------------------------------------------------------------
# effective values

def _ae_extended_ndim(ndim: int, itpst: int) -> int:
    """NDIM of AUTO's extended AE systems for ISW=2/3: folds 2n+1, Hopf 2n+2, branch
    points 2n+2 (u, psi, PAR(ICP(2)), b or PAR(ICP(3)); cont_bploci.c)."""
    return {1: 2 * ndim + 2, 2: 2 * ndim + 1, 3: 2 * ndim + 2}.get(itpst, ndim)


def effective(c: Constants, *, restart_npar: Optional[int] = None,
              restart_itp: Optional[int] = None, restart_ndim: Optional[int] = None,
              restart_npari: int = 0, **overrides: Any) -> Dict[str, Any]:
    """The values the kernel runs with (AUTO's INIT adjustments applied).

    Every key of ``KEYS`` is present, with integer indices, plus ``NUZR``
    (number of UZR+UZSTOP values) and ``ITPST`` (type of the curve for
    two-parameter loci, 0 otherwise).  Changes made:

    * DS=0 -> 0.1; DSMIN=0 -> 1e-4|DS|; DS, DSMAX *(1+1e-7), DSMIN /(1+1e-7);
    * ICP for IPS=2 gets 11 appended if absent;
    * NPAR = max(NPAR, max ICP, restart_npar), at least 11 for IPS=+-1, 2 or
      >= 7, at least 12 for IPS=2 with ISP in (2, 4) (torus angle PAR(12));
    * IPS=2: NBC=NDIM, NINT=1; THL={11: 0} for IPS=2/12 when THL is unset;
    * |ISW|=2 (or ISW=3) from a fold/Hopf/BP point of an AE problem (``restart_itp`` or the
      TY constant): NDIM 2n+1 / 2n+2 / 2n+2, ITPST = the point's type;
    * |ISW|=2 from an LPC / BP / PD / TR of cycles or a point of such a curve (IPS=2): the
      extended NDIM, NBC, NINT, NPAR (+ NPARI internal parameters) and the active
      parameters LOCUS_ICP (``_cycle_locus``); ``restart_ndim`` tells the starting-data
      run (a record of the user's NDIM) from the curve, ``restart_npari`` where a
      record's internal parameters are;
    * UZR/UZSTOP -> lists of (index, value) (UZR's negative index = stop);
      SP/STOP -> lists of (type, count) (``parse_spec``).

    ``overrides`` (e.g. ``NDIM=8``, ``IRS=4``) are applied last, for facts
    only the caller knows.
    """
    e: Dict[str, Any] = {k: c.get(k) for k in KEYS}
    ips, ndim, isw, isp = e["IPS"], e["NDIM"], e["ISW"], e["ISP"]

    icp = c.resolved("ICP")
    if ips == 2 and 11 not in icp:
        icp.append(11)
    e["ICP"] = icp
    if "THL" in c:
        e["THL"] = c.resolved("THL")
    else:
        e["THL"] = {11: 0.0} if ips in (2, 12) else {}
    for key in ("THU", "PAR", "U"):
        e[key] = c.resolved(key)
    for key in ("UZR", "UZSTOP"):
        e[key] = [(i, float(v)) for i, vals in c.resolved(key).items()
                  for v in (vals if isinstance(vals, list) else [vals])]
    e["NUZR"] = len(e["UZR"]) + len(e["UZSTOP"])
    e["SP"] = [parse_spec(s) for s in e["SP"]]
    e["STOP"] = [parse_spec(s) for s in e["STOP"]]

    ds = e["DS"] if e["DS"] != 0 else 0.1
    dsmin = e["DSMIN"] if e["DSMIN"] != 0 else 1e-4 * abs(ds)
    e["DS"] = ds * (1 + 1e-7)
    e["DSMAX"] = e["DSMAX"] * (1 + 1e-7)
    e["DSMIN"] = dsmin / (1 + 1e-7)

    npar = max([e["NPAR"]] + [i for i in icp if i > 0])
    if ips in (1, -1, 2) or ips >= 7:
        npar = max(npar, 11)
    if ips == 2 and isp in (2, 4):
        npar = max(npar, 12)
    # AUTO numbers the internal parameters of loci of cycles after this NPAR; a restart
    # record that has them (NPARI > 0) says where they are
    npar_user = npar
    if restart_npar and restart_npari:
        npar_user = int(restart_npar) - int(restart_npari)
    if restart_npar:
        npar = max(npar, int(restart_npar))
    e["NPAR"] = npar

    if ips == 2:
        e["NBC"], e["NINT"] = ndim, 1

    start_itp = restart_itp
    if e["TY"]:
        start_itp = ty_code(re.sub(r"\d+$", "", e["TY"]))
    itpst = 0
    if (abs(isw) == 2 or isw == 3) and start_itp:
        base = fortran_mod(start_itp, 10)
        itpst = abs(base) if base in (1, 2, 3, 5, 6, 7, 8) else abs(start_itp) // 10
        if ips in AE_IPS:
            e["NDIM"] = _ae_extended_ndim(ndim, itpst)
        elif ips == 2 and (itpst == 6 or (itpst in (5, 7, 8) and abs(isw) == 2)):
            _cycle_locus(e, ndim, itpst, icp, restart_ndim, npar_user)
    e["ITPST"] = itpst
    e.update(overrides)
    return e


def _cycle_locus(e: Dict[str, Any], ndim: int, itpst: int, icp: list,
                 restart_ndim: Optional[int], npar: int) -> None:
    """IPS = 2, |ISW| = 2 at an LPC (5), PD (7) or TR (8) (a BP of cycles (6): see the
    branch below): AUTO-07p's extended BVP
    (u, v) or (u, vr, vi), NDIM 2n / 3n, NBC = NDIM, NINT 3 / 2 / 3, and its internal
    parameters after the user's NPAR: theta PAR(NPAR+1) and the norm PAR(NPAR+2) for LPC,
    the norm PAR(NPAR+1) for PD and TR (NPAR grows by 2 / 1); the torus angle is PAR(12).
    From a record of the user's NDIM (a point of a periodic branch) the run generates the
    starting data: ISW = -2, NMX = 5, ILP = ISP = 0.  The kernel reads the slots back from
    the effective NPAR."""
    if itpst == 6:
        # a BP of cycles (cont_cycbp.c): (u, w), w the adjoint null function; k =
        # PAR(NPAR+1), the norm PAR(NPAR+2), and for ISW = 2 (a symmetric problem) the
        # unfolding beta PAR(NPAR+3); ISW = 3 (generic) frees a third problem parameter
        # instead.  Its starting data (from a TY 6 record of the user's NDIM) is our own 2n
        # run, not AUTO-07p's 4n one; both are written with ISW = -2 / -3, ending in TY 69.
        generic = e["ISW"] == 3
        e["NDIM"] = e["NBC"] = 2 * ndim
        e["NINT"], e["NPARI"] = 4, 2 if generic else 3
        e["NPAR"] = npar + e["NPARI"]
        p1 = icp[0]
        rest = [i for i in icp[1:] if i not in (11, p1)]
        if restart_ndim is not None and int(restart_ndim) == ndim:
            e.update(ISW=-e["ISW"], NMX=5, ILP=0, ISP=0)
            e["LOCUS_ICP"] = [p1, 11, npar + 2] + ([] if generic else [npar + 3]) + [npar + 1]
        else:
            e["LOCUS_ICP"] = ([p1, 11] + rest[:2 if generic else 1]
                              + ([] if generic else [npar + 3]) + [npar + 1])
        return
    k = 3 if itpst == 8 else 2
    e["NDIM"] = e["NBC"] = k * ndim
    e["NINT"] = 2 if itpst == 7 else 3
    e["NPARI"] = 2 if itpst == 5 else 1   # s. header: AUTO reads the slots back from it
    e["NPAR"] = npar + e["NPARI"]
    stage1 = restart_ndim is not None and int(restart_ndim) == ndim
    p1, a, b = icp[0], npar + 1, npar + 2
    p2 = next((i for i in icp[1:] if i not in (11, p1)), None)
    if stage1:
        e.update(ISW=-2, NMX=5, ILP=0, ISP=0)
        active = {5: [p1, 11, b, a], 7: [p1, 11, a], 8: [p1, 11, 12, a]}[itpst]
    else:
        active = {5: [p1, 11, p2, a], 7: [p1, p2, 11], 8: [p1, p2, 11, 12]}[itpst]
    e["LOCUS_ICP"] = [i for i in active if i is not None]


def decode_text(data: bytes, name: Optional[str], error=ConstantsError) -> str:
    """UTF-8 text of a file (a leading BOM dropped); bytes that are not UTF-8
    raise `error` naming the file and the line."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - data.rfind(b"\n", 0, exc.start)
        raise error(f"not UTF-8 text (byte 0x{data[exc.start]:02x} at column {col})",
                    line=line, path=name) from None


# the file reader lives in constfile.py; these names stay importable from here
from .constfile import parse_constants, parse_constants_runs  # noqa: E402,F401
