"""The kernel's own b./s./d. writer (csrc/output.c via cwriter.py) against
the Python writers (io.py): every example and shipped case is run twice,
writer='python' and writer='c', and the files must be byte-identical and
the Result objects equal.  Plus the error paths: an output file that cannot
be opened, and a run that breaks (NaN) keeps readable files.

The truth here is io.py's writers, themselves tested against the stock
AUTO-07p's golden files (test_io.py, test_compare.py).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.errors import KernelError
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
CONSTANTS = REPO / "constants"

_ARRAYS = ("t", "u", "par", "icp", "rldot", "udot", "umax", "umin", "ev", "ev_logabs")
_SCALARS = ("ibr", "ntot", "stable", "itp", "lab", "new_branch", "ips", "ndim", "ntst", "ncol",
            "nins", "niter")


def _same_float(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def assert_results_equal(a, b) -> None:
    """Two Results of the same run: every point field, the notes, the kernel counts."""
    assert len(a.points) == len(b.points)
    for k, (p, q) in enumerate(zip(a.points, b.points)):
        for f in _SCALARS:
            assert getattr(p, f) == getattr(q, f), f"point {k}: {f}"
        for f in ("measure", "ds_next"):
            assert _same_float(getattr(p, f), getattr(q, f)), f"point {k}: {f}"
        for f in _ARRAYS:
            x, y = getattr(p, f), getattr(q, f)
            assert (x is None) == (y is None), f"point {k}: {f}"
            if x is not None:
                assert np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True), \
                    f"point {k}: {f}"
        assert p.fn.keys() == q.fn.keys()
        assert all(_same_float(p.fn[key], q.fn[key]) for key in p.fn)
    assert a.notes == b.notes
    assert (a.kernel.status, a.kernel.npoints, a.kernel.nlabels) == \
        (b.kernel.status, b.kernel.npoints, b.kernel.nlabels)


def run_both(tmp_path: Path, constants, equations=None, restart_of=None, **kw):
    """Run with both writers into tmp/python and tmp/c; compare files and Results.
    ``restart_of``: {'python': res, 'c': res} -- each writer restarts from its own s. file."""
    out = {}
    for w in ("python", "c"):
        d = tmp_path / w
        d.mkdir(parents=True, exist_ok=True)
        restart = None if restart_of is None else restart_of[w].files["s"]
        out[w] = run(constants, equations, outdir=d, writer=w, restart=restart, **kw)
    for k in ("b", "s", "d"):
        pb = Path(out["python"].files[k]).read_bytes()
        cb = Path(out["c"].files[k]).read_bytes()
        if pb != cb:   # name the first differing line
            pl, cl = pb.decode().splitlines(), cb.decode().splitlines()
            n = next((i for i, (x, y) in enumerate(zip(pl, cl)) if x != y), min(len(pl), len(cl)))
            pytest.fail(f"{k}. files differ at line {n + 1}:\n python: "
                        f"{pl[n] if n < len(pl) else '<end>'}\n c:      "
                        f"{cl[n] if n < len(cl) else '<end>'}")
    assert_results_equal(out["python"], out["c"])
    assert out["c"].points, "the run computed nothing: the comparison would be empty"
    return out


# ------------------------------------------------------------------ AUTO-07p's examples
def test_ab_and_its_periodic_restart(examples_dir, tmp_path):
    r1 = run_both(tmp_path, examples_dir / "ab/c.ab.1", EXAMPLES / "ab.c")
    assert any(p.type_name == "HB" for p in r1["c"].labelled)
    r2 = run_both(tmp_path, examples_dir / "ab/c.ab.2", EXAMPLES / "ab.c", restart_of=r1)
    assert r2["c"].points[0].ips == 2


def test_lorenz_and_its_periodic_restart(examples_dir, tmp_path):
    r1 = run_both(tmp_path, examples_dir / "lor/c.lor.1", EXAMPLES / "lor.c")
    run_both(tmp_path, examples_dir / "lor/c.lor.2", EXAMPLES / "lor.c", restart_of=r1)


def test_pitchfork_with_branch_switching(examples_dir, tmp_path):
    r = run_both(tmp_path, examples_dir / "pf/c.pf", EXAMPLES / "pf.c")
    assert sum(p.new_branch for p in r["c"].points) >= 2   # section repeats in b.


def test_ab8_many_columns(examples_dir, tmp_path):
    run_both(tmp_path, examples_dir / "ab8/c.ab8.1", EXAMPLES / "ab8.c")


# ------------------------------------------------------------------ the shipped cases
def test_case1a_case2a_case2po(tmp_path):
    r1 = run_both(tmp_path, CONSTANTS / "c.case1a")
    r2 = run_both(tmp_path, CONSTANTS / "c.case2a", restart_of=r1)
    run_both(tmp_path, CONSTANTS / "c.case2po", restart_of=r2)
    # NTST 400: multipliers beyond double range -> the d. 'overflows:  log|mu| =' lines
    fine = run_both(tmp_path / "fine", CONSTANTS / "c.case2po", restart_of=r2, NTST=400, NMX=4)
    assert "overflows:  log|mu| =" in Path(fine["c"].files["d"]).read_text()


def test_case4a(tmp_path):
    run_both(tmp_path, CONSTANTS / "c.case4a")


# ------------------------------------------------------------------ number fields
def test_extreme_numbers_in_every_field(tmp_path):
    """Exponents beyond +-99, NaN and Inf in b./s./d. fields, direction blocks (IIS=3)."""
    src = tmp_path / "big.c"
    src.write_text(BIG_MODEL)
    c = tmp_path / "c.big"
    c.write_text("NDIM = 3, IPS = 1, ICP = [1, 2, 3], NMX = 12, DS = 0.1, DSMAX = 0.1, "
                 "NPR = 3, IIS = 3, ISP = 1, PAR = {2: 1e-150, 3: 1e250}, U = {2: -1e120}\n")
    r = run_both(tmp_path, c, src)
    b = Path(r["c"].files["b"]).read_text()
    assert "E+250" in b and "E-150" in b


BIG_MODEL = r"""
#include "auto_f2c.h"
/* u1 = p1, u2 = -1e120 (constant), u3 = p1 * 1e200: huge and tiny values everywhere */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    f[0] = par[0] - u[0];
    f[1] = -1e120 - u[1];
    f[2] = 1e200 * par[0] - u[2];
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ u[0] = 0; u[1] = -1e120; u[2] = 0; par[0] = 0; return 0; }
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
int pvls() { return 0; }
"""


# ------------------------------------------------------------------ error paths
def test_unopenable_output_is_a_clear_error(examples_dir, tmp_path):
    (tmp_path / "b.pf").mkdir()   # a directory where the b. file should go (fails even as root)
    with pytest.raises(KernelError) as e:
        run(examples_dir / "pf/c.pf", EXAMPLES / "pf.c", outdir=tmp_path, writer="c")
    msg = str(e.value)
    assert "b.pf" in msg and "cannot open" in msg
    assert e.value.status == -8


NAN_MODEL = Path(__file__).resolve().parent / "models" / "nan_beyond_half.c"


def test_nan_run_keeps_identical_readable_files(tmp_path):
    src = NAN_MODEL
    c = tmp_path / "c.nan"
    c.write_text("NDIM = 1, IPS = 1, ICP = [1], NMX = 200, DS = 0.02, DSMAX = 0.05, RL1 = 2.0, "
                 "NPR = 5\n")
    files = {}
    for w in ("python", "c"):
        d = tmp_path / w
        d.mkdir()
        with pytest.raises(KernelError) as e:
            run(c, src, outdir=d, writer=w)
        assert e.value.result.points
        files[w] = {k: (d / f"{k}.nan").read_bytes() for k in "bsd"}
    assert files["python"] == files["c"]
    bif = aio.read_b(tmp_path / "c" / "b.nan")
    assert 10 <= len(bif[0]["PAR(1)"]) and bif[0]["PAR(1)"].max() <= 0.5 + 1e-12
    assert len(aio.read_s(tmp_path / "c" / "s.nan")) >= 2


def test_unknown_writer_is_rejected(examples_dir, tmp_path):
    with pytest.raises(ValueError, match="writer"):
        run(examples_dir / "pf/c.pf", EXAMPLES / "pf.c", outdir=tmp_path, writer="fortran")


# ------------------------------------------------------------------ the C number formatter
FMT_DRIVER = r"""
#include "output.c"
/* output.c's only kernel dependency, not exercised here */
int abk_fail(abk_work *w, int status, const char *fmt, ...) { (void)w; (void)fmt; return status; }
/* reads lines 'hexfloat width digits exp_digits', prints the field between bars */
int main(void)
{
    char hex[64];
    int width, digits, expd;
    char buf[80];
    while (scanf("%63s %d %d %d", hex, &width, &digits, &expd) == 4) {
        es_field(buf, strtod(hex, NULL), width, digits, expd);
        printf("|%s|\n", buf);
    }
    return 0;
}
"""


def _tricky_values(rng) -> list:
    vals = [0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, -2.2250738585072014e-308,
            1.7976931348623157e308, 1.0, -1.0, 0.1, 0.5, 1.25, 2.5e-3, 9.99999999995,
            9.999999999949999, 99999.5, 0.30000000000000004, 1e100, 9.9999e99, 1e-100, 1e-99]
    vals += [10.0 ** k for k in range(-320, 309)]
    vals += [m * 10.0 ** k for k in range(-30, 30) for m in (1.5, 2.25, 4.000000000005, 7.5)]
    vals += list(rng.standard_normal(20000) * 10.0 ** rng.integers(-12, 12, 20000))
    vals += list(rng.uniform(-1, 1, 5000) * 10.0 ** rng.integers(-310, 308, 5000))
    # exactly representable decimal ties at 11 and 6 significant digits
    vals += [float(n) / 2 ** 4 for n in rng.integers(1, 10 ** 12, 3000)]
    return vals


def test_c_number_fields_match_fortran_es(tmp_path):
    """es_field (output.c, fast path + snprintf fallback) against io.fortran_es on
    powers of ten, rounding ties, subnormals, huge exponents and random values."""
    import subprocess
    drv = tmp_path / "fmt.c"
    drv.write_text(FMT_DRIVER)
    exe = tmp_path / "fmt"
    subprocess.run(["gcc", "-O2", "-std=gnu17", f"-I{REPO / 'csrc' / 'include'}",
                    f"-I{REPO / 'csrc'}", str(drv), "-o", str(exe), "-lm"], check=True,
                   capture_output=True, text=True, timeout=600)
    vals = _tricky_values(np.random.default_rng(7))
    specs = [(19, 10, 3), (14, 5, 0), (12, 4, 0), (11, 4, 0), (8, 5, 0)]
    lines, want = [], []
    for v in vals:
        for w, d, e in specs:
            lines.append(f"{float(v).hex()} {w} {d} {e}")
            want.append(aio.fortran_es(v, w, d, e or None))
    r = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True,
                       text=True, check=True, timeout=600)
    got = [ln[1:-1] for ln in r.stdout.splitlines()]
    assert len(got) == len(want)
    bad = [(lines[i], want[i], got[i]) for i in range(len(want)) if want[i] != got[i]]
    assert not bad, bad[:10]


def test_point_callback_for_labelled_points_only(examples_dir):
    """abk_callbacks.point_cb_labelled_only: the callback sees exactly the labelled points."""
    from abhv_auto.engine.build import load_equations
    from abhv_auto.engine.constants import effective, parse_constants
    from abhv_auto.engine.kernel import solve
    from abhv_auto.engine.runner import _Start

    full = run(examples_dir / "pf/c.pf", EXAMPLES / "pf.c")
    eq = load_equations(EXAMPLES / "pf.c")
    u0, par0 = eq.stpnt(0.0, ndim=1)
    start = _Start(t=np.zeros(1), u=np.asarray(u0[:1], float).reshape(1, 1),
                   par=np.asarray(par0, float))
    got = []
    kr = solve(eq, effective(parse_constants(examples_dir / "pf/c.pf")), start=start,
               on_point=got.append, labelled_only=True)
    assert kr.npoints == len(full.points) > len(got) > 0
    assert [(p.lab, p.itp, p.ntot) for p in got] == \
        [(p.lab, p.itp, p.ntot) for p in full.labelled]
