/* jump: u' = p - u - H(p - 0.5) (H the unit step), for the kernel's MX path:
 * the equilibrium u = p jumps to u = p - 1 at p = 0.5, so no step across
 * it converges and the branch must end in MX. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)dfdu; (void)dfdp; (void)ijac;
    f[0] = par[0] - u[0] - (par[0] > 0.5 ? 1.0 : 0.0);
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    par[0] = 0.0;
    u[0] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
