/* pf: the pitchfork normal form u' = p u - u^3, p = PAR(1), from the trivial
 * state at p = -1. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp;
    double x = u[0], p = par[0];
    f[0] = p * x - x * x * x;
    if (ijac == 0) return 0;
    dfdu[0] = p - 3 * x * x;
    if (ijac == 1) return 0;
    dfdp[0] = x;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    par[0] = -1.0;
    u[0] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
