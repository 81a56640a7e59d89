/* x' = p1 + p2 x - x^2: at p2 = 0 one fold, exactly at p1 = 0, x = 0 (issue 22, class 7:
   c.fold0 sets NTST = 0 and NCOL = 0, which an equilibrium run ignores, AUTO too).  The
   fold curve in (p1, p2) is p1 = -p2^2 / 4 at x = p2 / 2 (c.fold0.2), and an ordinary run
   from a point of it (c.fold0.3, class 8) follows the equilibria p1 = x^2 - p2 x. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    f[0] = par[0] + par[1] * u[0] - u[0] * u[0];
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    par[0] = 1.0;
    par[1] = 0.0;
    u[0] = 1.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
