#include "auto_f2c.h"
/* u' = u^2 + p^2: at (0, 0) the whole augmented Jacobian vanishes */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    f[0] = u[0] * u[0] + par[0] * par[0];
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par) { u[0] = 0; par[0] = 0; return 0; }
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
int pvls() { return 0; }
