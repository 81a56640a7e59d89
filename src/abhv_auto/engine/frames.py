"""Results for the Python ecosystem: diagrams as pandas DataFrames, solutions as xarray
Datasets, saved and loaded as NetCDF.

* ``diagram_frame(source)``: one row per point of a bifurcation diagram, with the
  columns ``branch`` (BR, signed as the b. file prints it: negative on periodic
  branches), ``point`` (the point number), ``TY`` (AUTO's type code), ``type`` (its
  letters, '' for an unlabelled point), ``label`` (LAB, 0 when unlabelled), ``stable``
  (nullable boolean: <NA> where the b. file shows no stability), then the b. file's
  columns by their titles: the parameters and norms by their names ('b', 'L2-NORM',
  'MAX x', 'T' ...).  From a Result (full double precision), a Bifurcation (read_b) or
  a b. file path (the file's 10 digits).
* ``solutions_dataset(source)``: the labelled solutions, dims label x mesh x state:
  ``u`` (label, mesh, state) and ``t`` (label, mesh) padded with NaN past each
  solution's ``ntpl`` mesh points, ``par`` (label, parameter) and one variable per named
  parameter, the labels' branch/point/TY/type/stable/ntst/ncol, and from a Result
  the complex ``eigenvalues`` (equilibria, IPS 1) or ``multipliers`` (Floquet
  multipliers of periodic orbits, IPS 2), dim ``ev``.  From a Result, a SolutionFile
  (read_s) or an s. file path (which holds no eigenvalues).
* ``save_netcdf(ds, path)`` / ``load_netcdf(path)``: NetCDF-4 through h5netcdf; the
  complex variables are stored as their real and imaginary parts (NetCDF has no
  complex type) and joined again on loading, so the loaded Dataset is identical to the
  saved one, bit for bit.

AUTO's b./s./d. files stay the faithful export and import; these are views of them.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Literal, Optional, Sequence, Tuple, Union

from .lazynp import np

from .constants import AE_IPS, PERIODIC_IPS, Constants, effective as _effective, ty_name
from .results import Bifurcation, Solution, SolutionFile, point_number

if TYPE_CHECKING:   # pandas and xarray load on first use, not with the package
    import pandas
    import xarray

    from .runner import Result

#: what diagram_frame reads: a run, a read_b result, or a b. file
DiagramSource = Union["Result", Bifurcation, str, "os.PathLike[str]"]
#: what solutions_dataset reads: a run, a read_s result (or list of Solutions), an s. file
SolutionsSource = Union["Result", SolutionFile, Sequence[Solution], str, "os.PathLike[str]"]
_Row = Tuple[int, int, int, str, int, Optional[bool], Any]

__all__ = ["diagram_frame", "solutions_dataset", "save_netcdf", "load_netcdf",
           "FRAME_KEYS", "NETCDF_ENGINE"]

#: the columns every diagram frame starts with, before the b. file's own
FRAME_KEYS = ("branch", "point", "TY", "type", "label", "stable")
#: xarray's NetCDF engine: NetCDF-4 (HDF5) files through h5py, no C library to build;
#: int64, strings and compression (scipy's NetCDF-3 writer has no int64 or strings)
NETCDF_ENGINE: Literal["h5netcdf"] = "h5netcdf"
_COMPLEX_TAG = "abhv_auto_complex_parts"


# ---------------------------------------------------------------- diagrams
def diagram_frame(source: DiagramSource, *, constants: Optional[Constants] = None
                  ) -> "pandas.DataFrame":
    """The bifurcation diagram of a Result, a Bifurcation or a b. file as a DataFrame,
    one row per point (see the module docstring for the columns); `constants` gives a
    b. file without a header its parnames/unames."""
    import pandas as pd
    if isinstance(source, (str, os.PathLike)):
        from .io import read_b
        source = read_b(source, constants=constants)
    if isinstance(source, Bifurcation):
        titles, rows = _bifurcation_rows(source)
    elif hasattr(source, "points") and hasattr(source, "constants"):
        titles, rows = _result_rows(source)
    else:
        raise TypeError(f"diagram_frame takes a Result, a Bifurcation (read_b) or a b. file "
                        f"path, not {type(source).__name__}")
    clash = [t for t in titles if t in FRAME_KEYS]
    if clash or len(set(titles)) != len(titles):
        raise ValueError(f"b. file column titles {titles} repeat a title or use one of "
                         f"{FRAME_KEYS}: rename the parameter (parnames/unames)")
    cols: Dict[str, Any] = {k: [r[i] for r in rows] for i, k in enumerate(FRAME_KEYS)}
    frame = pd.DataFrame({
        "branch": np.array(cols["branch"], dtype=np.int64),
        "point": np.array(cols["point"], dtype=np.int64),
        "TY": np.array(cols["TY"], dtype=np.int64),
        "type": np.array(cols["type"], dtype=object),
        "label": np.array(cols["label"], dtype=np.int64),
        "stable": pd.array(cols["stable"], dtype="boolean"),
    })
    values = np.array([r[len(FRAME_KEYS)] for r in rows], dtype=float).reshape(
        len(rows), len(titles))
    for j, t in enumerate(titles):
        frame[t] = values[:, j]
    return frame


def _bifurcation_rows(bif: Bifurcation) -> Tuple[List[str], List[_Row]]:
    titles = list(bif[0].columns) if len(bif) else []
    rows = []
    shown = True
    for br in bif:
        if list(br.columns) != titles:
            raise ValueError(f"the sections of {bif.path or 'the diagram'} have different "
                             f"columns ({titles} and {br.columns}): one frame per section")
        # a later section repeats only the column titles: it keeps the run's IPS and ISW
        here = _shows_stability_header(br)
        shown = shown if here is None else here
        for i in range(len(br)):
            pt = int(br.pt[i])
            rows.append((br.br, abs(pt), int(br.ty[i]), ty_name(int(br.ty[i])),
                         int(br.lab[i]), (pt < 0) if shown else None, br.data[i]))
    return titles, rows


def _shows_stability_header(br: Any) -> Optional[bool]:
    """Whether PT's sign means stability in this section: from the IPS and ISW of its
    header (AUTO's rule, io._shows_stability); None when the header has no IPS."""
    from .io import _shows_stability
    ips = isw = None
    for line in br.header:
        toks = line.replace("=", " = ").split()
        for key in ("IPS", "ISW"):
            if key in toks:
                k = toks.index(key)
                try:
                    value = int(toks[k + 2])
                except (IndexError, ValueError):
                    continue
                if key == "IPS":
                    ips = value
                else:
                    isw = value
    if ips is None:
        return None
    return _shows_stability(ips, isw or 1)


def _result_rows(result: "Result") -> Tuple[List[str], List[_Row]]:
    from . import io as aio
    c: Constants = result.constants
    eff = result.effective if result.effective is not None else _effective(c)
    cols = aio._Columns(c, eff, int(c.get("NDIM")))
    isw = int(eff["ISW"])
    rows = []
    for p in result.points:
        shown = aio._shows_stability(p.ips, isw)
        br = -abs(p.ibr) if p.ips in (2, 12) else abs(p.ibr)
        stable = (None if p.stable is None else bool(p.stable)) if shown else None
        rows.append((br, point_number(p.ntot), int(p.itp), ty_name(int(p.itp)), int(p.lab),
                     stable, np.asarray(cols.values(p), float)))
    return list(cols.titles), rows


# ---------------------------------------------------------------- solutions
class _Record:
    """What the Dataset holds of one labelled solution, from a Point or a Solution."""

    def __init__(self, *, lab, ibr, ntot, itp, ips, ntst, ncol, t, u, par, ev, stable):
        self.lab, self.ibr, self.ntot, self.itp, self.ips = lab, ibr, ntot, itp, ips
        self.ntst, self.ncol, self.t, self.u, self.par = ntst, ncol, t, u, par
        self.ev, self.stable = ev, stable


def _records(source: Any, constants: Optional[Constants]
             ) -> Tuple[List["_Record"], Dict[int, str], Dict[int, str], str]:
    """(records, unames, parnames, name) of a Result, a SolutionFile or an s. file."""
    if isinstance(source, (str, os.PathLike)):
        from .io import read_s
        path = Path(source)
        source = read_s(path, constants=constants)
        name = path.name[2:] if path.name.startswith("s.") else path.name
    else:
        name = getattr(source, "name", None) or ""
    if isinstance(source, SolutionFile) or (isinstance(source, list) and all(
            isinstance(s, Solution) for s in source)):
        recs = [_Record(lab=s.lab, ibr=s.ibr, ntot=s.ntot, itp=s.itp, ips=s.ips, ntst=s.ntst,
                        ncol=s.ncol, t=np.asarray(s.t, float), u=np.atleast_2d(s.u),
                        par=np.asarray(s.par, float), ev=None, stable=None) for s in source]
        first = source[0] if len(source) else None
        unames = dict(getattr(first, "unames", {}) or {})
        parnames = dict(getattr(first, "parnames", {}) or {})
        where = getattr(source, "path", None)
        return recs, unames, parnames, (Path(where).name if where else name)
    if hasattr(source, "labelled") and hasattr(source, "constants"):
        c = source.constants
        eff = source.effective if source.effective is not None else _effective(c)
        npar = int(eff["NPAR"])
        recs = []
        for p in source.labelled:
            u = np.atleast_2d(np.asarray(p.u, float))
            ae = p.ips in AE_IPS
            par = np.zeros(npar)
            src = np.asarray(p.par, float)[:npar]
            par[:len(src)] = src
            recs.append(_Record(lab=int(p.lab), ibr=abs(int(p.ibr)), ntot=point_number(p.ntot),
                                itp=int(p.itp), ips=int(p.ips), ntst=0 if ae else int(p.ntst),
                                ncol=0 if ae else int(p.ncol),
                                t=np.zeros(1) if ae else np.asarray(p.t, float).ravel(),
                                u=u, par=par, ev=np.asarray(p.ev, complex).ravel(),
                                stable=p.stable))
        return (recs, dict(c.get("unames") or {}), dict(c.get("parnames") or {}),
                str(source.name))
    raise TypeError(f"solutions_dataset takes a Result, a SolutionFile (read_s) or an s. "
                    f"file path, not {type(source).__name__}")


def solutions_dataset(source: SolutionsSource, *, constants: Optional[Constants] = None
                      ) -> "xarray.Dataset":
    """The labelled solutions of a Result, a SolutionFile or an s. file as an xarray
    Dataset with dims label x mesh x state (see the module docstring); `constants`
    gives an s. file (which has no names) its unames/parnames."""
    import xarray as xr
    recs, unames, parnames, name = _records(source, constants)
    n = len(recs)
    nmesh = max((len(r.t) for r in recs), default=0)
    nstate = max((r.u.shape[1] for r in recs), default=0)
    npar = max((len(r.par) for r in recs), default=0)
    u = np.full((n, nmesh, nstate), np.nan)
    t = np.full((n, nmesh), np.nan)
    par = np.full((n, npar), np.nan)
    for k, r in enumerate(recs):
        u[k, :r.u.shape[0], :r.u.shape[1]] = r.u
        t[k, :len(r.t)] = r.t
        par[k, :len(r.par)] = r.par
    # strings as numpy unicode: what the NetCDF reader gives back, so a round trip is exact
    states = np.array([unames.get(i, f"U({i})") for i in range(1, nstate + 1)], dtype=str)
    pnames = np.array([parnames.get(i, "") for i in range(1, npar + 1)], dtype=str)

    def ints(attr):
        return ("label", np.array([getattr(r, attr) for r in recs], dtype=np.int64))

    data: Dict[str, Any] = {
        "u": (("label", "mesh", "state"), u, {"long_name": "the solution U(i) at the mesh "
                                              "times t (NaN past ntpl)"}),
        "t": (("label", "mesh"), t, {"long_name": "mesh times in [0, 1] (times the period "
                                     "for seconds); 0 for an equilibrium"}),
        "ntpl": ("label", np.array([len(r.t) for r in recs], dtype=np.int64),
                 {"long_name": "mesh points of the solution (1 for an equilibrium)"}),
        "par": (("label", "parameter"), par, {"long_name": "PAR(1..NPAR)"}),
        "branch": ints("ibr"), "point": ints("ntot"), "TY": ints("itp"), "ips": ints("ips"),
        "ntst": ints("ntst"), "ncol": ints("ncol"),
        "type": ("label", np.array([ty_name(r.itp) for r in recs], dtype=str)),
    }
    for i, nm in sorted(parnames.items()):
        if 1 <= i <= npar and nm not in data and nm not in ("label", "mesh", "state"):
            data[nm] = ("label", par[:, i - 1].copy(), {"long_name": f"PAR({i})"})
    if any(r.ev is not None for r in recs):
        data["stable"] = ("label", np.array([-1 if r.stable is None else int(bool(r.stable))
                                             for r in recs], dtype=np.int8),
                          {"flag_values": np.array([-1, 0, 1], dtype=np.int8),
                           "flag_meanings": "unknown unstable stable"})
        for var, kinds, what in (("eigenvalues", AE_IPS, "eigenvalues of dF/dU"),
                                 ("multipliers", PERIODIC_IPS, "Floquet multipliers")):
            chosen = [r for r in recs if r.ips in kinds and r.ev is not None]
            if not chosen:
                continue
            width = max(len(r.ev) for r in chosen)
            ev = np.full((n, width), complex(np.nan, np.nan))
            for k, r in enumerate(recs):
                if r.ips in kinds and r.ev is not None:
                    ev[k, :len(r.ev)] = r.ev
            data[var] = (("label", "ev"), ev, {"long_name": what + " (NaN: not computed)"})
    coords = {"label": np.array([r.lab for r in recs], dtype=np.int64),
              "mesh": np.arange(nmesh, dtype=np.int64), "state": states,
              "parameter": np.arange(1, npar + 1, dtype=np.int64),
              "parameter_name": ("parameter", pnames)}
    attrs = {"title": f"abhv_auto solutions {name}".strip(), "source": name,
             "Conventions": "CF-1.8"}
    return xr.Dataset(data, coords=coords, attrs=attrs)


# ---------------------------------------------------------------- NetCDF
def save_netcdf(ds: "xarray.Dataset", path: Union[str, "os.PathLike[str]"]) -> Path:
    """Write `ds` (a solutions_dataset, or any Dataset) as NetCDF-4 (h5netcdf); complex
    variables go as <name>_real/<name>_imag and come back joined in load_netcdf."""
    path = Path(path)
    out = ds.copy()
    for name in list(out.data_vars):
        var = out[name]
        if np.iscomplexobj(var.values):
            attrs = dict(var.attrs)
            out = out.drop_vars([name])
            out[f"{name}_real"] = (var.dims, var.values.real.copy(),
                                   dict(attrs, **{_COMPLEX_TAG: f"{name} real"}))
            out[f"{name}_imag"] = (var.dims, var.values.imag.copy(),
                                   {_COMPLEX_TAG: f"{name} imag"})
    # the variables' order, so the loaded Dataset lists them as the saved one did
    out.attrs["abhv_auto_variable_order"] = " ".join(str(v) for v in ds.data_vars)
    out.to_netcdf(path, engine=NETCDF_ENGINE)
    return path


def load_netcdf(path: Union[str, "os.PathLike[str]"]) -> "xarray.Dataset":
    """A Dataset written by save_netcdf, complex variables joined again (loaded into
    memory: the file is closed on return)."""
    import xarray as xr
    with xr.open_dataset(path, engine=NETCDF_ENGINE) as f:
        ds = f.load()
    parts: Dict[str, Dict[str, Any]] = {}
    for name in list(ds.data_vars):
        tag = ds[name].attrs.get(_COMPLEX_TAG)
        if tag:
            base, part = tag.rsplit(" ", 1)
            parts.setdefault(base, {})[part] = ds[name]
    for base, p in parts.items():
        re_, im = p["real"], p["imag"]
        attrs = {k: v for k, v in re_.attrs.items() if k != _COMPLEX_TAG}
        ds = ds.drop_vars([f"{base}_real", f"{base}_imag"])
        joined = np.empty(re_.shape, dtype=complex)   # parts assigned: exact for inf/nan
        joined.real, joined.imag = re_.values, im.values
        ds[base] = (re_.dims, joined, attrs)
    order = str(ds.attrs.pop("abhv_auto_variable_order", "")).split()
    if order and set(order) == set(ds.data_vars):
        ds = ds[order]
    return ds

