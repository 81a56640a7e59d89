"""Starting orbits for IRS = 0 periodic runs: AUTO's `dat='NAME'` table and stpnt(t).

`dat='NAME'` names a table NAME.dat, one row per time: t, U(1), ..., U(NDIM).  As the
stock AUTO-07p does, the table is read as a piecewise-linear orbit, its time scaled to
[0, 1] (t - t_first) / (t_last - t_first), the period PAR(11) = t_last - t_first set
BEFORE the user's stpnt is called (so a stpnt that sets PAR(11) itself wins, and its
other parameters apply), and the orbit interpolated onto a mesh of NTST intervals
adapted to the data (the table's time points may be anything increasing).

Without dat, a periodic IRS = 0 start samples stpnt(t) at the NTST*NCOL + 1 points of a
uniform mesh, t in [0, 1], as AUTO does.

Both give (t, u, par) on a collocation mesh (NTST, NCOL), which the kernel takes like
a restart record with the same mesh; PAR=/U= overrides are applied by the runner.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, List, Optional, Tuple

from .lazynp import np

from .constants import parse_number
from .errors import ConstantsError, RestartError

# AUTO's NPARX: stpnt always sees 36 parameters
_NPAR = 36


def find_dat(name: str, places: Iterable[Path]) -> Path:
    """NAME.dat (or NAME itself when it already ends in .dat) in the first of `places`
    that has it; FileNotFoundError naming every place otherwise."""
    fname = name if name.endswith(".dat") else f"{name}.dat"
    places = [Path(p) for p in places]
    if Path(fname).is_absolute():
        places = [Path("/")]
    for d in places:
        f = d / fname
        if f.is_file():
            return f
    raise FileNotFoundError(f"starting data for dat='{name}' not found: looked for {fname} in "
                            f"{', '.join(str(d) for d in places)}")


def read_dat(path: Path, ndim: int) -> Tuple[np.ndarray, np.ndarray]:
    """(t, u) of a dat table: t (n,), u (n, ndim).  Columns past NDIM + 1 are ignored,
    as in AUTO's list-directed read; '#'/'!' start comments.  Bad rows raise a one-line
    ConstantsError naming the file and line."""
    path = Path(path)
    ts: List[float] = []
    us: List[List[float]] = []
    lines: List[int] = []
    with open(path) as fh:
        for lineno, line in enumerate(fh, 1):
            text = line.split("#", 1)[0].split("!", 1)[0].replace(",", " ").split()
            if not text:
                continue
            if len(text) < ndim + 1:
                raise ConstantsError(f"expected t and NDIM = {ndim} values, found {len(text)} "
                                     "number(s)", key="dat", line=lineno, path=str(path))
            try:
                row = [parse_number(x) for x in text[:ndim + 1]]
            except ValueError as exc:
                raise ConstantsError(str(exc), key="dat", line=lineno, path=str(path)) from None
            if not all(np.isfinite(row)):
                raise ConstantsError("non-finite value", key="dat", line=lineno, path=str(path))
            if ts and not row[0] > ts[-1]:
                raise ConstantsError(f"time {row[0]:g} is not after the previous row's "
                                     f"{ts[-1]:g} (t must increase)", key="dat", line=lineno,
                                     path=str(path))
            ts.append(row[0])
            us.append(row[1:])
            lines.append(lineno)
    if len(ts) < 2:
        raise ConstantsError(f"needs at least two rows (t, U(1..{ndim})), found {len(ts)}",
                             key="dat", path=str(path))
    return np.array(ts), np.array(us)


def collocation_times(tm: np.ndarray, ncol: int) -> np.ndarray:
    """The NTST*NCOL + 1 times of a mesh tm[0..NTST]: NCOL equal parts per interval,
    as an s. record stores them."""
    ntst = len(tm) - 1
    frac = np.arange(ncol) / ncol
    inner = (tm[:-1, None] + frac[None, :] * np.diff(tm)[:, None]).ravel()
    return np.append(inner, tm[-1])


def adapted_mesh(s: np.ndarray, u: np.ndarray, ntst: int) -> np.ndarray:
    """A mesh of `ntst` intervals on [0, 1] for the piecewise-linear periodic data (s, u)
    (s scaled time): it equidistributes the interpolation error estimate
    h^2 |u''|, i.e. equal integrals of |u''|^(1/2) per interval, with |u''| from the
    jumps of the slopes between neighbouring data intervals (wrapping around, as the
    data are one period).  A small uniform share keeps every interval finite."""
    h = np.diff(s)
    slope = np.diff(u, axis=0) / h[:, None]
    nxt = np.roll(slope, -1, axis=0)
    prv = np.roll(slope, 1, axis=0)
    hn, hp = np.roll(h, -1), np.roll(h, 1)
    # second derivative on each data interval: slope change across it
    d2 = np.abs(nxt - prv) / (hp / 2 + h + hn / 2)[:, None]
    density = np.sqrt(d2.sum(axis=1))
    total = float(np.sum(density * h))
    if not total > 0:
        return np.linspace(0.0, 1.0, ntst + 1)
    density = density + 0.05 * total   # at most ~20x finer where the data curve
    cum = np.concatenate([[0.0], np.cumsum(density * h)])
    targets = np.linspace(0.0, cum[-1], ntst + 1)
    tm = np.interp(targets, cum, s)
    tm[0], tm[-1] = 0.0, 1.0
    return tm


def dat_start(path: Path, eq, ndim: int, ntst: int, ncol: int
              ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(t, u, par, period) of a dat start on an adapted (NTST, NCOL) mesh; `eq` is the
    loaded model whose stpnt supplies the parameters (called with PAR(11) = period)."""
    times, table = read_dat(path, ndim)
    period = float(times[-1] - times[0])
    s = (times - times[0]) / period
    tm = adapted_mesh(s, table, ntst)
    t = collocation_times(tm, ncol)
    u = np.column_stack([np.interp(t, s, table[:, i]) for i in range(ndim)])
    par0 = np.zeros(_NPAR)
    par0[10] = period
    _, par = eq.stpnt(0.0, ndim=ndim, par=par0)
    return t, u, np.asarray(par, float), period


def stpnt_orbit(eq, ndim: int, ntst: int, ncol: int
                ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, u, par) of stpnt(t) sampled on the uniform (NTST, NCOL) mesh, t in [0, 1];
    par from the call at t = 0.  RestartError when stpnt leaves the period unset."""
    t = collocation_times(np.linspace(0.0, 1.0, ntst + 1), ncol)
    u = np.empty((len(t), ndim))
    par: Optional[np.ndarray] = None
    for q, tq in enumerate(t):
        uq, pq = eq.stpnt(float(tq), ndim=ndim)
        u[q] = uq[:ndim]
        if par is None:
            par = np.asarray(pq, float)
    return t, u, par
