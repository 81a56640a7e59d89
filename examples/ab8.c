/* ab8: the ab reaction (U1, U2 as in ab.c) plus six slaved components,
 * NDIM = 8:
 *   U3' = 3 U2^2 - 28 U3                       (U3 = 3 U2^2 / 28)
 *   Uk' = (k-2) U(k-1) - (k-1) Uk,  k = 4..8   (Uk = 2 U3 / (k-1))
 * These reproduce the equilibria of AUTO's ab8 run in
 * tests/data/auto07p/ab8 (b.ab8.1, s.ab8.1) to all printed
 * digits; the slaved block is stable (eigenvalues -28, -3, ..., -7), so the
 * stability of the ab block decides the PT signs. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)icp;
    double u1 = u[0], u2 = u[1], p1 = par[0], p2 = par[1], p3 = par[2];
    double e = exp(u2);
    f[0] = -u1 + p1 * (1 - u1) * e;
    f[1] = -u2 + p1 * p2 * (1 - u1) * e - p3 * u2;
    f[2] = 3 * u2 * u2 - 28 * u[2];
    for (int k = 3; k < 8; k++) f[k] = (k - 1) * u[k - 1] - k * u[k];
    if (ijac == 0) return 0;
    for (int i = 0; i < ndim * ndim; i++) dfdu[i] = 0;
#define J(i, j) dfdu[(i) + (j) * ndim]
    J(0, 0) = -1 - p1 * e;
    J(1, 0) = -p1 * p2 * e;
    J(0, 1) = p1 * (1 - u1) * e;
    J(1, 1) = -1 + p1 * p2 * (1 - u1) * e - p3;
    J(2, 1) = 6 * u2;
    J(2, 2) = -28;
    for (int k = 3; k < 8; k++) {
        J(k, k - 1) = k - 1;
        J(k, k) = -k;
    }
#undef J
    if (ijac == 1) return 0;
    for (int i = 0; i < ndim * 3; i++) dfdp[i] = 0;
    dfdp[0] = (1 - u1) * e;
    dfdp[1] = p2 * (1 - u1) * e;
    dfdp[ndim + 1] = p1 * (1 - u1) * e;
    dfdp[2 * ndim + 1] = -u2;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)t;
    par[0] = 0.0;
    par[1] = 14.0;
    par[2] = 2.0;
    for (int i = 0; i < ndim; i++) u[i] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
