"""build.py: the cffi declarations, compiling/caching/loading, and the generated model's numbers."""
import math
import subprocess

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from abhv_auto.engine import build
from abhv_auto.engine.build import BUILD_STATS, ffi
from abhv_auto.vehicle.equations import load_equations, model_source
from abhv_auto.engine.errors import BuildError
from abhv_auto.vehicle.model import NOMINAL_TRIM, ParameterError, Parameters

from test_model import MODEL_MD, reference_rhs

SCHEDULE = ([2.0, 6.0, 9.0, 12.0, 15.0], [0.12, 0.2, 0.27, 0.3, 0.45])


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ABHV_AUTO_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))
    monkeypatch.delenv("ABHV_AUTO_ASAN", raising=False)


@pytest.fixture
def eq():
    return load_equations(kernel=False)


def ref4(x, par, c=MODEL_MD):
    return reference_rhs(x, math.radians(par[0]), par[1], c)


def ref5(x, par):
    f = reference_rhs(x, math.radians(par[0]), x[4])
    return np.append(f, (x[2] - x[1]) - math.radians(par[2]))


def fd_jac(fun, z, rel=1e-3, floor=1e-2):
    """Fourth-order central differences (5-point stencil) of fun at z, by columns."""
    cols = []
    for j in range(len(z)):
        h = rel * max(abs(z[j]), floor)
        e = np.zeros(len(z))
        e[j] = h
        cols.append((-fun(z + 2 * e) + 8 * fun(z + e) - 8 * fun(z - e) + fun(z - 2 * e)) / (12 * h))
    return np.array(cols).T


def assert_jac_close(J, Jfd, rel=1e-7, atol=1e-13):
    """Entries agree to rel times their row's size (atol covers rows that are exactly zero,
    where the differences are rounding noise)."""
    scale = np.max(np.abs(Jfd), axis=1, keepdims=True)
    err = np.abs(J - Jfd)
    assert np.all(err <= rel * scale + atol), np.max(err / (scale + atol))


def random_points(n, ndim, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = np.array([rng.uniform(3, 9), rng.uniform(-0.15, 0.15), rng.uniform(-0.4, 0.4),
                      rng.uniform(-0.05, 0.05)] + ([rng.uniform(0.1, 1.2)] if ndim == 5 else []))
        par = np.zeros(36)
        par[:3] = rng.uniform(-15, 20), rng.uniform(0.1, 1.2), rng.uniform(-3, 3)
        yield x, par


# ---------------------------------------------------------------- cdef

C_LAYOUT = r"""
#include <stdio.h>
#include <stddef.h>
#include "abk.h"
int main(void) {
    printf("%zu %zu %zu %zu %zu %zu\n", sizeof(abk_settings), sizeof(abk_point),
           sizeof(abk_solution), sizeof(abk_info), sizeof(user_function_list), sizeof(abk_callbacks));
    printf("%zu %zu %zu %zu\n", offsetof(abk_settings, thl), offsetof(abk_settings, start_labelled),
           offsetof(abk_point, fn_tr), offsetof(abk_info, message));
    return 0;
}
"""


def test_cdef_matches_the_c_layout(tmp_path):
    src = tmp_path / "layout.c"
    src.write_text(C_LAYOUT)
    exe = tmp_path / "layout"
    inc = build.csrc_dir() / "include"
    subprocess.run(["gcc", "-std=gnu17", f"-I{inc}", str(src), "-o", str(exe)], check=True, timeout=600)
    sizes, offsets = [list(map(int, line.split()))
                      for line in subprocess.run([str(exe)], capture_output=True, text=True,
                                                 check=True, timeout=600).stdout.splitlines()]
    assert sizes == [ffi.sizeof(t) for t in ("abk_settings", "abk_point", "abk_solution",
                                             "abk_info", "user_function_list", "abk_callbacks")]
    assert offsets == [ffi.offsetof("abk_settings", "thl"), ffi.offsetof("abk_settings", "start_labelled"),
                       ffi.offsetof("abk_point", "fn_tr"), ffi.offsetof("abk_info", "message")]
    icp = dict(ffi.typeof("abk_settings").fields)["icp"]
    assert icp.type.length == 64  # ABK_MAXLIST substituted
    assert ffi.typeof("user_func_t *").kind == "function"
    assert "abk_solve" in build._cdef_source(inc)


# ---------------------------------------------------------------- the generated model

def test_f_matches_reference_and_jacobians_are_exact(eq):
    for x, par in random_points(12, 4):
        f, dfdu, dfdp = eq.func(x, par, ijac=2)
        np.testing.assert_allclose(f, ref4(x, par), rtol=1e-12, atol=1e-14)
        assert dfdu.shape == (4, 4) and dfdp.shape == (4, 36)
        assert_jac_close(dfdu, fd_jac(lambda z: ref4(z, par), x))
        assert_jac_close(dfdu, fd_jac(lambda z: eq.func(z, par)[0], x))
        p12 = par[:2].copy()
        pfun = lambda q: ref4(x, np.r_[q, par[2:]])
        assert_jac_close(dfdp[:, :2], fd_jac(pfun, p12))
        assert np.all(dfdp[:, 2:] == 0)
    f, dfdu, dfdp = eq.func(x, par)
    assert dfdu is None and dfdp is None


def test_ndim5_matches_reference_and_jacobians_are_exact(eq):
    for x, par in random_points(8, 5):
        f, dfdu, dfdp = eq.func(x, par, ijac=2)
        np.testing.assert_allclose(f, ref5(x, par), rtol=1e-12, atol=1e-14)
        assert dfdu.shape == (5, 5)
        assert_jac_close(dfdu, fd_jac(lambda z: ref5(z, par), x))
        pfun = lambda q: ref5(x, np.r_[q, par[3:]])
        assert_jac_close(dfdp[:, :3], fd_jac(pfun, par[:3].copy()))
        assert np.all(dfdp[:, 1] == 0) and np.all(dfdp[:, 3:] == 0)


def test_nominal_trim_stpnt_pvls_and_eigenvalues(eq):
    for ndim in (4, 5):
        u, par = eq.stpnt(ndim=ndim)
        assert par.shape == (36,)
        np.testing.assert_array_equal(par[:3], [12.546604844712, 0.268, 0.0])
        np.testing.assert_array_equal(u[:4], NOMINAL_TRIM.u)
        if ndim == 5:
            assert u[4] == 0.268
        np.testing.assert_array_equal(eq.stpnt(t=0.7, ndim=ndim)[0], u)  # periodic starts
        f, dfdu, dfdp = eq.func(u, par, ijac=2)
        # residual relative to the size of the terms that cancel in each equation
        scale = np.abs(dfdu) @ np.abs(u) + np.abs(dfdp[:, :3]) @ np.abs(par[:3])
        assert np.all(np.abs(f) <= 1e-9 * scale), f / scale
        out = eq.pvls(u, par)
        gamma = math.degrees(u[2] - u[1])
        np.testing.assert_allclose(out[3:7], [gamma, 1.6473636, 1.6473636, 0.268], atol=1e-7)
        assert out[3] == pytest.approx(0.0, abs=1e-14)
        np.testing.assert_array_equal(out[:3], par[:3])
    u, par = eq.stpnt()
    ev = np.sort_complex(np.linalg.eigvals(eq.func(u, par, ijac=1)[1]))
    assert ev[0].real == pytest.approx(-1.7627, abs=5e-5)
    assert ev[3].real == pytest.approx(1.6931, abs=5e-5)
    assert np.allclose(ev[1:3].real, -0.0008, atol=5e-5)
    assert sorted(ev[1:3].imag) == pytest.approx([-0.00632, 0.00632], abs=5e-6)
    # pvls away from trim: gamma, alpha, theta in degrees, phi = PAR(2) / U(5)
    out = eq.pvls([6.0, 0.1, -0.05, 0.0], np.r_[3.0, 0.7, np.zeros(34)])
    np.testing.assert_allclose(out[3:7], [math.degrees(-0.15), math.degrees(0.1),
                                          math.degrees(-0.05), 0.7], rtol=1e-14)
    assert eq.pvls([6.0, 0.1, -0.05, 0.0, 0.9], np.zeros(36))[6] == 0.9


def test_rhs_batch_and_errors(eq):
    U = np.array([x for x, _ in random_points(5, 4)])
    par = np.r_[10.0, 0.4, np.zeros(34)]
    np.testing.assert_allclose(eq.rhs_batch(U, par), [ref4(x, par) for x in U], rtol=1e-12, atol=1e-14)
    with pytest.raises(build.UserRoutineError, match="NDIM = 3"):
        eq.func(np.ones(3), par)
    with pytest.raises(ValueError, match="36"):
        eq.func(U[0], np.zeros(40))


def test_parameter_change_rebuilds_and_same_parameters_hit_the_cache():
    a = load_equations(kernel=False)
    before = dict(BUILD_STATS)
    mtime = a.so_path.stat().st_mtime_ns
    b = load_equations(kernel=False)
    assert b.so_path == a.so_path and b.lib is a.lib
    assert BUILD_STATS["compiles"] == before["compiles"]
    assert BUILD_STATS["cache_hits"] == before["cache_hits"] + 1
    assert a.so_path.stat().st_mtime_ns == mtime
    changed = Parameters.default().replace(m=320.0, z_T=7.0)
    c = load_equations(params=changed, kernel=False)
    assert BUILD_STATS["compiles"] == before["compiles"] + 1
    assert c.so_path != a.so_path and c.source_path != a.source_path
    assert changed.content_hash() in c.source_path.read_text()
    x, par = next(random_points(1, 4))
    np.testing.assert_allclose(c.func(x, par)[0], ref4(x, par, dict(MODEL_MD, m=320.0, z_T=7.0)),
                               rtol=1e-12, atol=1e-14)
    assert not np.allclose(c.func(x, par)[0], a.func(x, par)[0])
    d = load_equations(params={"m": 320.0, "z_T": 7.0}, kernel=False)  # mapping of changes
    assert d.so_path == c.so_path
    assert not list(build.cache_dir().rglob("*.tmp"))
    with pytest.raises(ParameterError, match="valid names"):
        load_equations(params={"mass": 1.0}, kernel=False)


def test_schedule_model():
    eq = load_equations(schedule=SCHEDULE, kernel=False)
    spline = CubicSpline(*SCHEDULE)  # not-a-knot, scipy's default
    x = np.array([6.5, 0.03, 0.02, 0.001])
    for de in list(SCHEDULE[0]) + [4.1, 10.3, 0.5, 17.0]:  # nodes, between, outside
        par = np.r_[de, 99.0, np.zeros(34)]  # PAR(2) must be ignored
        phi = eq.pvls(x, par)[6]
        assert phi == pytest.approx(float(spline(de)), abs=1e-13)
        f, _, dfdp = eq.func(x, par, ijac=2)
        np.testing.assert_allclose(f, ref4(x, np.r_[de, float(spline(de))]), rtol=1e-12, atol=1e-14)
        fd = fd_jac(lambda q: ref4(x, np.r_[q[0], float(spline(q[0]))]), np.array([de]), rel=1e-4, floor=1.0)
        assert_jac_close(dfdp[:, :1], fd, rel=1e-6)
        assert np.all(dfdp[:, 1] == 0)
    for de, phi in zip(*SCHEDULE):
        assert eq.pvls(x, np.r_[de, np.zeros(35)])[6] == pytest.approx(phi, abs=1e-14)
    with pytest.raises(build.UserRoutineError):
        eq.func(np.ones(5), np.zeros(36))  # a schedule file implements NDIM 4 only
    with pytest.raises(ValueError):
        load_equations(schedule=SCHEDULE, ndim=5, kernel=False)


def test_broken_source_raises_build_error_with_compiler_message():
    src = '#include "auto_f2c.h"\nint func(integer ndim) { return undefined_thing + ndim; }\n'
    with pytest.raises(BuildError) as e:
        build.build_library(src, kernel=False)
    assert "undefined_thing" in str(e.value) and "error" in str(e.value)
    assert not list(build.cache_dir().rglob("*.tmp"))
    with pytest.raises(BuildError, match="not found"):
        build.build_library("/nonexistent/abhv.c", kernel=False)


PF_SOURCE = """#include "auto_f2c.h"
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{ (void)ndim; (void)icp; (void)dfdp; f[0] = par[0]*u[0] - u[0]*u[0]*u[0];
  if (ijac >= 1) dfdu[0] = par[0] - 3*u[0]*u[0]; return 0; }
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ (void)ndim; (void)t; u[0] = 0; par[0] = -1; return 0; }
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
int pvls() { return 0; }
"""


def test_user_file_path_and_text(tmp_path):
    src = tmp_path / "pf.c"
    src.write_text(PF_SOURCE)
    pf = load_equations(src, ndim=1, kernel=False)
    assert pf.source_path == src.resolve() and pf.ndim == 1
    f, J, _ = pf.func([2.0], [3.0], ijac=1)
    assert f[0] == pytest.approx(-2.0) and J[0, 0] == pytest.approx(-9.0)
    u, par = pf.stpnt()
    assert u[0] == 0 and par[0] == -1
    same = load_equations(src.read_text(), ndim=1, kernel=False)
    assert same.source_path != pf.source_path and same.func([2.0], [3.0])[0][0] == pytest.approx(-2.0)
    with pytest.raises(ValueError, match="generated"):
        load_equations(src, params=Parameters.default())
    no_ndim = load_equations(src, kernel=False)
    with pytest.raises(ValueError, match="ndim"):
        no_ndim.stpnt()


def test_asan_build_is_a_separate_library():
    plain = build.build_library(model_source(Parameters.default(), None), kernel=False)
    asan = build.build_library(model_source(Parameters.default(), None), kernel=False, asan=True)
    assert asan != plain and "-asan" in asan.name and asan.is_file()


def test_kernel_sources_are_compiled_in_and_part_of_the_cache_key(tmp_path, monkeypatch):
    """A stand-in kernel (one .c file calling LAPACK) in a private csrc tree."""
    import shutil
    fake = tmp_path / "csrc"
    shutil.copytree(build.csrc_dir() / "include", fake / "include")
    kernel_c = fake / "version.c"
    body = """#include "abk.h"
extern void dgesv_(int *n, int *nrhs, double *a, int *lda, int *ipiv, double *b, int *ldb, int *info);
const char *abk_version(void) {
    int n = 1, one = 1, ipiv, info; double a = 2.0, b = 4.0;
    dgesv_(&n, &one, &a, &n, &ipiv, &b, &n, &info);   /* links -llapack: b = 2 */
    return (info == 0 && b == 2.0) ? "%s" : "lapack failed";
}
"""
    kernel_c.write_text(body % "fake-1")
    monkeypatch.setenv("ABHV_AUTO_CSRC", str(fake))
    eq = load_equations()
    assert ffi.string(eq.lib.abk_version()) == b"fake-1"
    assert np.all(np.abs(eq.func(*eq.stpnt())[0]) < 1e-10)
    kernel_c.write_text(body % "fake-2")  # a kernel change must rebuild
    eq2 = load_equations()
    assert eq2.so_path != eq.so_path and ffi.string(eq2.lib.abk_version()) == b"fake-2"
    (fake / "version.c").unlink()
    with pytest.raises(BuildError, match="no kernel sources"):
        load_equations()


@pytest.mark.skipif(not list(build.csrc_dir().glob("*.c")), reason="kernel sources not present yet")
def test_full_library_with_kernel():
    eq = load_equations()
    assert ffi.string(eq.lib.abk_version())
    u, par = eq.stpnt()
    assert np.all(np.abs(eq.func(u, par)[0]) < 1e-10)


def test_repeated_func_calls_are_identical(eq):
    """The generated model keeps no state between calls (its speed is for make bench)."""
    u, par = eq.stpnt()
    first = [np.array(a, copy=True) for a in eq.func(u, par, 2)]
    for _ in range(2000):
        again = eq.func(u, par, 2)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))


def test_user_files_link_against_one_kernel_library(tmp_path, monkeypatch):
    """The kernel is compiled once into libabk-<hash>.so; each user file is compiled alone
    and linked against it (a dependency found beside the user library)."""
    import shutil
    fake = tmp_path / "csrc"
    shutil.copytree(build.csrc_dir() / "include", fake / "include")
    (fake / "version.c").write_text('#include "abk.h"\nconst char *abk_version(void) '
                                    '{ return "shared-kernel"; }\n')
    monkeypatch.setenv("ABHV_AUTO_CSRC", str(fake))
    one = tmp_path / "one.c"
    one.write_text(PF_SOURCE)
    two = tmp_path / "two.c"
    two.write_text(PF_SOURCE.replace("par[0] = -1", "par[0] = -2"))
    before = dict(BUILD_STATS)
    a = load_equations(one, ndim=1)
    b = load_equations(two, ndim=1)
    assert BUILD_STATS["kernel_builds"] == before["kernel_builds"] + 1
    assert BUILD_STATS["compiles"] == before["compiles"] + 2
    assert BUILD_STATS["links"] == before["links"] + 2
    assert ffi.string(a.lib.abk_version()) == ffi.string(b.lib.abk_version()) == b"shared-kernel"
    assert a.stpnt()[1][0] == -1 and b.stpnt()[1][0] == -2
    kernel = build.kernel_library(False)
    assert kernel.parent == a.so_path.parent and kernel.name.startswith("libabk-")
    for lib in (a, b):
        needed = subprocess.run(["readelf", "-d", str(lib.so_path)], capture_output=True,
                                text=True, timeout=600).stdout
        assert f"[{kernel.name}]" in needed and "$ORIGIN" in needed
    # the user library alone holds the user table, not the kernel's code
    syms = subprocess.run(["nm", "-D", "--defined-only", str(a.so_path)], capture_output=True,
                          text=True, timeout=600).stdout
    assert " user" in syms and "abk_version" not in syms
    # an edited user file is one compile and one link, the kernel library is reused
    one.write_text(PF_SOURCE.replace("par[0] = -1", "par[0] = -3"))
    c = load_equations(one, ndim=1)
    assert c.stpnt()[1][0] == -3 and c.so_path != a.so_path
    assert BUILD_STATS["kernel_builds"] == before["kernel_builds"] + 1
    assert BUILD_STATS["compiles"] == before["compiles"] + 3


def test_unchanged_kernel_is_not_rehashed(tmp_path, monkeypatch):
    """The kernel's content hash is remembered by (path, size, mtime) of its files; a
    changed file (even of the same size) is hashed again."""
    import shutil
    fake = tmp_path / "csrc"
    shutil.copytree(build.csrc_dir() / "include", fake / "include")
    src = fake / "k.c"
    src.write_text("int abk_k(void) { return 1; }\n")
    monkeypatch.setenv("ABHV_AUTO_CSRC", str(fake))
    calls = []
    real = build._content_hash
    monkeypatch.setattr(build, "_content_hash", lambda files: calls.append(1) or real(files))
    k1 = build._kernel_key(False)
    build._STAMPS.clear()  # a new process: only the stamps file remains
    assert build._kernel_key(False) == k1 and len(calls) == 1
    src.write_text("int abk_k(void) { return 2; }\n")
    k2 = build._kernel_key(False)
    assert k2 != k1 and len(calls) == 2
