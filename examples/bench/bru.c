/* bru: the Brusselator reaction-diffusion system on 0 < x < L, discretised by
 * second-order finite differences on N = NDIM/2 interior points (h = L/(N+1)),
 * with the uniform state held at both ends (Dirichlet):
 *   u_t = Du u_xx + A - (B + 1) u + u^2 v,   v_t = Dv v_xx + B u - u^2 v,
 *   u(0) = u(L) = A,  v(0) = v(L) = B/A.
 * Unknowns interleaved (U(2j+1) = u_j, U(2j+2) = v_j), so the Jacobian is banded.
 * PAR(1) = B (continued), PAR(2) = A, PAR(3) = Du, PAR(4) = Dv, PAR(5) = L.
 * The uniform state u = A, v = B/A is an equilibrium for every B; its Fourier mode k
 * loses stability in a Hopf bifurcation at B = 1 + A^2 + (Du + Dv) q_k^2 with the
 * discrete wave number q_k^2 = (4/h^2) sin^2(k pi h / (2 L)).  A benchmark family:
 * the same file serves every NDIM (even). */
#include "auto_f2c.h"
#include <string.h>

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)icp;
    const int n = (int)ndim / 2;
    const double B = par[0], A = par[1], L = par[4];
    const double h = L / (n + 1);
    const double cu = par[2] / (h * h), cv = par[3] / (h * h);
    const double ub = A, vb = B / A;
    for (int j = 0; j < n; j++) {
        double x = u[2 * j], y = u[2 * j + 1];
        double xl = j > 0 ? u[2 * j - 2] : ub, xr = j < n - 1 ? u[2 * j + 2] : ub;
        double yl = j > 0 ? u[2 * j - 1] : vb, yr = j < n - 1 ? u[2 * j + 3] : vb;
        f[2 * j] = cu * (xl - 2 * x + xr) + A - (B + 1) * x + x * x * y;
        f[2 * j + 1] = cv * (yl - 2 * y + yr) + B * x - x * x * y;
    }
    if (ijac == 0) return 0;
    memset(dfdu, 0, sizeof(doublereal) * (size_t)ndim * (size_t)ndim);
#define J(i, k) dfdu[(size_t)(i) + (size_t)(k) * (size_t)ndim]
    for (int j = 0; j < n; j++) {
        int iu = 2 * j, iv = 2 * j + 1;
        double x = u[iu], y = u[iv];
        J(iu, iu) = -2 * cu - (B + 1) + 2 * x * y;
        J(iu, iv) = x * x;
        J(iv, iu) = B - 2 * x * y;
        J(iv, iv) = -2 * cv - x * x;
        if (j > 0) { J(iu, iu - 2) = cu; J(iv, iv - 2) = cv; }
        if (j < n - 1) { J(iu, iu + 2) = cu; J(iv, iv + 2) = cv; }
    }
#undef J
    if (ijac == 1) return 0;
    for (int j = 0; j < n; j++) {   /* dF/dB; the ends' v = B/A depend on B too */
        dfdp[2 * j] = -u[2 * j];
        dfdp[2 * j + 1] = u[2 * j] + ((j == 0) + (j == n - 1)) * cv / A;
    }
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)t;
    par[0] = 5.0;     /* B, just below the first Hopf point (5.118 at N = 25) */
    par[1] = 2.0;     /* A */
    par[2] = 0.008;   /* Du */
    par[3] = 0.004;   /* Dv */
    par[4] = 1.0;     /* L */
    for (int j = 0; j < (int)ndim / 2; j++) {
        u[2 * j] = par[1];
        u[2 * j + 1] = par[0] / par[1];
    }
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
