/* bpgen: a transcritical family whose branch points are generic, so they
 * form curves in three parameters (BP continuation with ISW = 3; ISW = 2 in
 * (p1, p2) follows the unfolded system F + b psi = 0 with b != 0).  In the
 * coordinates a = x + 0.4 y, b = y - 0.3 x + 0.2 x^2 the equations are
 *   g1 = (p1 - p3^2) a - a^2 + p2 - p3 + 0.3 a b,   g2 = -b + p2 / 2 + 0.2 a^2
 * and f = M g with an invertible M.  A BP of a one-parameter family in p1
 * needs psi^T f_p1 = 0, i.e. a = 0, hence p2 = p3 (from g1 = 0), b = p2 / 2
 * and g1_a = p1 - p3^2 + 0.3 b = 0: the BP curve in (p1, p2, p3) is
 *   p2 = p3 = s,   p1 = s^2 - 0.15 s,   a = 0,  b = s / 2,
 * with a fold in p1 at s = 0.075.  PAR(1..3) = p1, p2, p3. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], p1 = par[0], p2 = par[1], p3 = par[2];
    double a = x + 0.4 * y, b = y - 0.3 * x + 0.2 * x * x;
    double g1 = (p1 - p3 * p3) * a - a * a + p2 - p3 + 0.3 * a * b;
    double g2 = -b + 0.5 * p2 + 0.2 * a * a;
    f[0] = g1 + 0.5 * g2;
    f[1] = -0.2 * g1 + g2;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    /* a = 0 at p2 = p3 = 0.5: b = 0.25, x = -0.4 y (a contraction) */
    double x = 0.0, y = 0.0;
    for (int i = 0; i < 80; i++) {
        x = -0.4 * y;
        y = 0.25 + 0.3 * x - 0.2 * x * x;
    }
    par[0] = -1.0;
    par[1] = 0.5;
    par[2] = 0.5;
    u[0] = x;
    u[1] = y;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
