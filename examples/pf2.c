/* pf2: two pitchforks of a Z2-symmetric system (u -> -u), and a secondary
 * pitchfork on a bifurcating branch.  In the coordinates a = x + 0.3 y,
 * b = y - 0.5 x (linear, so the symmetry stays u -> -u)
 *   g1 = a (p - a^2 - 0.5 b^2),  g2 = b (p - 1 - b^2 + 0.2 a^2),  f = M g:
 * the trivial branch has pitchforks at p = 0 (a-mode) and p = 1 (b-mode);
 * the a-branch a^2 = p, b = 0 has one at p = 1 / 1.2 (b-mode again), and
 * the b-branch b^2 = p - 1, a = 0 one at p - 0.5 (p - 1) = 0, i.e. p = -1
 * (outside the window). */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], p = par[0];
    double a = x + 0.3 * y, b = y - 0.5 * x;
    double g1 = a * (p - a * a - 0.5 * b * b), g2 = b * (p - 1.0 - b * b + 0.2 * a * a);
    f[0] = g1 - 0.4 * g2;
    f[1] = 0.3 * g1 + g2;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    par[0] = -0.5;
    u[0] = u[1] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
