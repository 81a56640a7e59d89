"""An independent reference for Hopf points of the ABHV model and their first Lyapunov
coefficient: nothing of the continuation kernel, only the sympy equations of MODEL.md
(vehicle/model.symbolic_rhs), their exact derivatives to third order, numpy eigenvectors
and Kuznetsov's formula (Elements of Applied Bifurcation Theory, 3rd ed., eq. (3.20)):

    l1 = Re[ <p, C(q,q,qbar)> - 2 <p, B(q, A^-1 B(q,qbar))>
             + <p, B(qbar, (2 i w I - A)^-1 B(q,q))> ] / (2 w),

    A q = i w q, A^T p = -i w p, <q, q> = <p, q> = 1, <x, y> = conj(x) . y.
Equilibria come from the trim Newton (vehicle/trim.py) along the Mach number."""
from __future__ import annotations

import functools
import math

import numpy as np


@functools.lru_cache(maxsize=None)
def _tensors():
    import sympy
    from abhv_auto.vehicle.model import symbolic_rhs
    rhs = symbolic_rhs(ndim=4)
    u = list(rhs.u)
    args = u + [rhs.par[1], rhs.par[2]]
    f = sympy.Array(list(rhs.f))
    jac = sympy.derive_by_array(f, u)           # [j, i] = dF_i / du_j
    hess = sympy.derive_by_array(jac, u)        # [k, j, i]
    third = sympy.derive_by_array(hess, u)      # [l, k, j, i]
    lam = lambda e: sympy.lambdify(args, e, "numpy")  # noqa: E731
    return lam(f), lam(jac), lam(hess), lam(third)


def derivatives(state, de, phi):
    """F, A = F_u, and the tensors B[i, j, k] = d2F_i/du_j du_k, C[i, j, k, l]."""
    f, jac, hess, third = _tensors()
    a = [*map(float, state), float(de), float(phi)]
    F = np.array(f(*a), float)
    A = np.array(jac(*a), float).T
    B = np.transpose(np.array(hess(*a), float), (2, 1, 0))
    C = np.transpose(np.array(third(*a), float), (3, 2, 1, 0))
    return F, A, B, C


def first_lyapunov(state, de, phi):
    """(l1, omega) at a Hopf point (the complex pair of A nearest the imaginary axis)."""
    _, A, B, C = derivatives(state, de, phi)
    ev, vec = np.linalg.eig(A)
    k = min((i for i in range(len(ev)) if ev[i].imag > 0), key=lambda i: abs(ev[i].real))
    w = ev[k].imag
    q = vec[:, k] / np.linalg.norm(vec[:, k])
    evl, vecl = np.linalg.eig(A.T)
    m = int(np.argmin(np.abs(evl - np.conj(ev[k]))))
    p = vecl[:, m]
    p = p / np.conj(np.vdot(p, q))              # <p, q> = 1
    b = lambda x, y: np.einsum("ijk,j,k->i", B, x, y)          # noqa: E731
    c = lambda x, y, z: np.einsum("ijkl,j,k,l->i", C, x, y, z)  # noqa: E731
    qb = np.conj(q)
    h11 = np.linalg.solve(A, b(q, qb))
    h20 = np.linalg.solve(2j * w * np.eye(len(A)) - A, b(q, q))
    val = np.vdot(p, c(q, q, qb)) - 2 * np.vdot(p, b(q, h11)) + np.vdot(p, b(qb, h20))
    return float(val.real / (2 * w)), float(w)
