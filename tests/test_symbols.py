"""Symbol hygiene of the kernel and user libraries (issue 20 item 4).

The kernel library exports only the API of csrc/include/abk.h (abk_* and getp); a user
library exports only its `user` table.  A user function named like a kernel function
(internal, exported, or a LAPACK routine the kernel calls) must change nothing.
"""
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from abhv_auto.engine import build
from abhv_auto.engine.build import ffi, load_equations
from abhv_auto.engine.runner import run

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# Names the kernel defines: ae_eval (internal, testfn.c), abk_msg (internal despite its
# prefix, internal.h), abk_version (exported), dgeev_ (LAPACK: the kernel's eigenvalues).
# Each user definition would break the run if it replaced the kernel's.
CLASHES = r"""
int ae_eval(void *w, void *ws, void *p, const double *b) { (void)w; (void)ws; (void)p; (void)b; return 0; }
void abk_msg(void *w, int level, const char *fmt, ...) { (void)w; (void)level; (void)fmt; }
const char *abk_version(void) { return "the user's"; }
void dgeev_(void) { }
"""


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ABHV_AUTO_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))
    monkeypatch.delenv("ABHV_AUTO_ASAN", raising=False)


def _dynamic_symbols(so: Path) -> set:
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def _header_functions() -> set:
    """Functions declared in abk.h and auto_f2c.h (not typedef'd pointer types)."""
    names = set()
    for h in ("abk.h", "auto_f2c.h"):
        text = (build.csrc_dir() / "include" / h).read_text()
        text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
        names |= set(re.findall(r"^[A-Za-z_][\w \*]*?\b(\w+)\s*\(", text, flags=re.M))
    return {n for n in names if n not in ("defined",)}


def test_kernel_exports_only_its_api():
    syms = _dynamic_symbols(build.kernel_library(False))
    api = _header_functions()
    assert {"abk_setup", "abk_solve", "abk_cleanup", "abk_get_info", "getp"} <= syms
    assert syms <= api, sorted(syms - api)
    # a few internal ones by name: all of them were exported before
    assert not syms & {"ae_eval", "abk_msg", "abk_call_func", "abk_set_getp_ctx"}


def test_user_library_exports_only_the_user_table(tmp_path):
    src = tmp_path / "abx.c"
    src.write_text((EXAMPLES / "ab.c").read_text() + CLASHES)
    eq = load_equations(src, ndim=2)
    assert _dynamic_symbols(eq.so_path) == {"user"}
    # the abk_* names looked up through the user library's handle are the kernel's
    assert ffi.string(eq.lib.abk_version()).decode() != "the user's"


def _b_rows(path: Path) -> list:
    """The b. file without the lines naming the equations file (e = '...')."""
    return [line for line in path.read_text().splitlines() if "e = '" not in line]


def test_user_function_named_like_a_kernel_function_changes_nothing(tmp_path):
    """ab (folds and a Hopf point) with and without user functions named like kernel
    ones: the same b. file, the HB found (dgeev_ replaced would lose it)."""
    plain, clash = tmp_path / "plain", tmp_path / "clash"
    for d, text in ((plain, ""), (clash, CLASHES)):
        d.mkdir()
        (d / "ab.c").write_text((EXAMPLES / "ab.c").read_text() + text)
        shutil.copy(EXAMPLES / "c.ab.1", d / "c.ab.1")
        run(d / "c.ab.1", equations=d / "ab.c", outdir=d)
    a, b = _b_rows(plain / "b.ab.1"), _b_rows(clash / "b.ab.1")
    assert len(a) > 50
    assert a == b
    types = {line.split()[2] for line in a if line.startswith("   1 ")}
    assert {"2", "3"} <= types   # LP and HB rows: the kernel's code ran


FORTRAN_CLASHES = """
SUBROUTINE DGEEV
END SUBROUTINE DGEEV

SUBROUTINE DGETRF
END SUBROUTINE DGETRF
"""


@pytest.mark.skipif(shutil.which("gfortran") is None, reason="no gfortran")
def test_fortran_subroutine_named_like_a_lapack_routine_changes_nothing(tmp_path):
    """A Fortran SUBROUTINE DGEEV is the symbol dgeev_, the LAPACK routine the kernel's
    eigenvalues call: the Fortran file is linked against the kernel library with only
    `user` exported, so the kernel still gets LAPACK's."""
    plain, clash = tmp_path / "plain", tmp_path / "clash"
    for d, text in ((plain, ""), (clash, FORTRAN_CLASHES)):
        d.mkdir()
        (d / "ab.f90").write_text((EXAMPLES / "ab.f90").read_text() + text)
        shutil.copy(EXAMPLES / "c.ab.1", d / "c.ab.1")
        res = run(d / "c.ab.1", equations=d / "ab.f90", outdir=d)
        assert _dynamic_symbols(res.equations.so_path) == {"user"}
    a, b = _b_rows(plain / "b.ab.1"), _b_rows(clash / "b.ab.1")
    assert a == b
    assert {"2", "3"} <= {line.split()[2] for line in a if line.startswith("   1 ")}
