/* bpsym: a pitchfork family whose branch points persist in two parameters
 * (a symmetric problem: BP continuation with ISW = 2).  In the coordinates
 *   a = x + 0.4 y,   b = y - 0.3 x + 0.2 x^2
 * the equations are g = (a (p1 - p2^2 + b) - a^3, -b + p2 + a^2 / 2) and
 * f = M g with an invertible M, so f is symmetric under a -> -a without any
 * coordinate axis being special.  The trivial branch a = 0, b = p2 has a
 * pitchfork where g1_a = p1 - p2^2 + p2 = 0: the BP curve is
 *   p1 = p2^2 - p2   (a = 0, b = p2),
 * with a fold in p1 (LP, type 12 on the curve) at p2 = 1/2, p1 = -1/4.
 * PAR(1) = p1, PAR(2) = p2. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], p1 = par[0], p2 = par[1];
    double a = x + 0.4 * y, b = y - 0.3 * x + 0.2 * x * x;
    double g1 = a * (p1 - p2 * p2 + b) - a * a * a, g2 = -b + p2 + 0.5 * a * a;
    f[0] = g1 + 0.5 * g2;
    f[1] = -0.2 * g1 + g2;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    /* a = 0, b = p2 = 0.2: x = -0.4 y, y = b + 0.3 x - 0.2 x^2 (a contraction) */
    double p2 = 0.2, x = 0.0, y = 0.0;
    for (int i = 0; i < 80; i++) {
        x = -0.4 * y;
        y = p2 + 0.3 * x - 0.2 * x * x;
    }
    par[0] = -1.0;
    par[1] = p2;
    u[0] = x;
    u[1] = y;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
