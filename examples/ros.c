/* ros: the Rossler system x' = -y - z, y' = x + a y, z' = b + z (x - c), a = PAR(1),
 * b = PAR(2), c = PAR(3): equilibria in a at b = 2, c = 4, the cycles born at their Hopf
 * point (a ~ 0.125), the first period doubling of the cascade and its curve in (a, c)
 * (issue 11: a generic, non-circular test of the PD curves of cycles, against the stock
 * AUTO-07p).  The start is the equilibrium x = (c - sqrt(c^2 - 4 a b)) / 2, y = -x / a,
 * z = x / a. */
#include "auto_f2c.h"
#include <math.h>

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], z = u[2], a = par[0], b = par[1], c = par[2];
    f[0] = -y - z;
    f[1] = x + a * y;
    f[2] = b + z * (x - c);
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    double a = 0.05, b = 2.0, c = 4.0;
    par[0] = a; par[1] = b; par[2] = c;
    double x = (c - sqrt(c * c - 4.0 * a * b)) / 2.0;
    u[0] = x; u[1] = -x / a; u[2] = x / a;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
