/* sqrtend: u' = u - sqrt(0.5 - p), for the kernel's non-finite path: the
 * equilibrium u = sqrt(0.5 - p) ends at p = 0.5, and a step past it makes
 * func return NaN, which must end the run with ABK_ERR_NONFINITE and a
 * message naming func, the component and the parameter value. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)dfdu; (void)dfdp; (void)ijac;
    f[0] = u[0] - sqrt(0.5 - par[0]);
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    par[0] = -1.0;
    u[0] = sqrt(1.5);
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
