"""The benchmark family's model (examples/bench/bru.c) against its analytic truth.

The uniform Brusselator state u = A, v = B/A is an equilibrium for every B; with the
second-order difference Laplacian on N interior points (h = L/(N+1), Dirichlet ends)
its Fourier mode k has the wave number q_k^2 = (4/h^2) sin^2(k pi h / (2L)) and loses
stability in a Hopf bifurcation where the 2x2 mode matrix has zero trace:
B = 1 + A^2 + (Du + Dv) q_k^2 (while its determinant stays positive).
"""
import math
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine.runner import run

BENCH = Path(__file__).resolve().parents[1] / "examples" / "bench"
A, DU, DV, L = 2.0, 0.008, 0.004, 1.0


def hopf_b(n: int, k: int = 1) -> float:
    h = L / (n + 1)
    q2 = 4.0 / h ** 2 * math.sin(k * math.pi * h / (2 * L)) ** 2
    return 1 + A ** 2 + (DU + DV) * q2


@pytest.mark.parametrize("n", [5, 25])
def test_uniform_state_hopf_matches_the_mode_analysis(n, tmp_path):
    res = run(BENCH / "c.bru.1", BENCH / "bru.c", NDIM=2 * n, outdir=tmp_path)
    hb = res.special("HB")
    assert len(hb) == 1
    assert hb[0].par[0] == pytest.approx(hopf_b(n), rel=1e-7, abs=1e-7)
    # the state stays uniform, and the spectrum at the Hopf point has the mode-1 pair on
    # the imaginary axis with omega^2 = det of the mode matrix
    u = hb[0].u[0]
    np.testing.assert_allclose(u[0::2], A, rtol=1e-10)
    np.testing.assert_allclose(u[1::2], hb[0].par[0] / A, rtol=1e-10)
    h = L / (n + 1)
    q2 = 4.0 / h ** 2 * math.sin(math.pi * h / (2 * L)) ** 2
    b = hb[0].par[0]
    det = (b - 1 - DU * q2) * (-A ** 2 - DV * q2) + b * A ** 2
    crit = min(hb[0].ev, key=lambda z: abs(z.real))
    assert abs(crit.real) < 1e-6 and abs(crit.imag) == pytest.approx(math.sqrt(det), rel=1e-6)
    stable = [p.stable for p in res.points if p.lab == 0]
    assert stable[0] is True and stable[-1] is False


def test_periodic_orbits_leave_the_hopf_point_at_its_period(tmp_path):
    n = 5
    eq = run(BENCH / "c.bru.1", BENCH / "bru.c", NDIM=2 * n, outdir=tmp_path)
    po = run(BENCH / "c.bru.2", BENCH / "bru.c", NDIM=2 * n, restart=eq, outdir=tmp_path, NMX=4)
    h = L / (n + 1)
    q2 = 4.0 / h ** 2 * math.sin(math.pi * h / (2 * L)) ** 2
    b = hopf_b(n)
    det = (b - 1 - DU * q2) * (-A ** 2 - DV * q2) + b * A ** 2
    first = po.points[0]
    assert first.par[10] == pytest.approx(2 * math.pi / math.sqrt(det), rel=1e-4)
    assert all(p.par[0] > b - 1e-9 for p in po.points)          # supercritical side
    assert po.points[-1].u[:, 0].max() > A                        # a genuine oscillation


def mode_spectrum(n: int, b: float) -> np.ndarray:
    """Every eigenvalue of the uniform state's Jacobian: the 2x2 mode matrices'."""
    h = L / (n + 1)
    out = []
    for k in range(1, n + 1):
        q2 = 4.0 / h ** 2 * math.sin(k * math.pi * h / (2 * L)) ** 2
        m = np.array([[b - 1 - DU * q2, A ** 2], [-b, -A ** 2 - DV * q2]])
        out.extend(np.linalg.eigvals(m))
    return np.array(out)


@pytest.mark.parametrize("n", [40, 100])
def test_the_whole_spectrum_of_a_large_system_is_the_mode_spectrum(n, tmp_path):
    """NDIM 80 and 200: past the order (75) where the kernel's eigenvalues come from
    the double-shift QR of the Hessenberg form instead of dgeev's multishift one.
    Every eigenvalue of every point against the 2x2 mode matrices' (numpy)."""
    res = run(BENCH / "c.bru.1", BENCH / "bru.c", NDIM=2 * n, NMX=6, outdir=tmp_path)
    assert len(res.points) >= 6
    for p in res.points:
        want = mode_spectrum(n, p.par[0])
        got = np.asarray(p.ev)
        assert len(got) == 2 * n
        scale = np.max(np.abs(want))
        # match each analytic eigenvalue to its nearest computed one, both ways
        d1 = np.min(np.abs(want[:, None] - got[None, :]), axis=1)
        d2 = np.min(np.abs(got[:, None] - want[None, :]), axis=1)
        assert max(d1.max(), d2.max()) <= 1e-11 * scale
