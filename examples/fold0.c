/* x' = p - x^2: one fold, exactly at p = 0, x = 0 (issue 22, class 7).  Its constants
   file c.fold0 sets NTST = 0 and NCOL = 0, which an equilibrium run ignores (AUTO too). */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    f[0] = par[0] - u[0] * u[0];
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    par[0] = 1.0;
    u[0] = 1.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
