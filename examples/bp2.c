/* bp2: a transcritical (PAR(1) = 0) and then a pitchfork (PAR(1) = 1) on one
 * branch, and the pitchfork again on the branch that crosses at the
 * transcritical: a run with automatic branch switching (MXBF) meets BPs in a
 * row and a BP on a switched branch.  In the coordinates
 *   a = x + 0.4 y - 0.1 p,   b = y - 0.3 x + 0.2 x^2 + 0.05 p
 * the equilibria are those of g = (a (p - a), b (p - 1 - b^2)) (f = M g with
 * an invertible M), so every branch is known exactly: a = 0 or a = p, and
 * b = 0 or b^2 = p - 1; none of them lies along a coordinate axis. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], p = par[0];
    double a = x + 0.4 * y - 0.1 * p, b = y - 0.3 * x + 0.2 * x * x + 0.05 * p;
    double g1 = a * (p - a), g2 = b * (p - 1.0 - b * b);
    f[0] = g1 + 0.5 * g2;
    f[1] = -0.2 * g1 + g2;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    /* a = b = 0 at p = -0.5: a fixed-point iteration (a contraction here) */
    double p = -0.5, x = 0.0, y = 0.0;
    for (int i = 0; i < 60; i++) {
        y = 0.3 * x - 0.2 * x * x - 0.05 * p;
        x = 0.1 * p - 0.4 * y;
    }
    par[0] = p;
    u[0] = x;
    u[1] = y;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
