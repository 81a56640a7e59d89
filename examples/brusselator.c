/* brusselator: the Brusselator reaction model, a worked example of the user guide
 * (docs/guide.md, "A worked example").
 *
 *   x' = a - (b + 1) x + x^2 y
 *   y' = b x - x^2 y
 *
 * PAR(1) = a, PAR(2) = b (the continuation parameter); U(1) = x, U(2) = y.
 * The only equilibrium is x = a, y = b/a; its Jacobian [[b-1, a^2], [-b, -a^2]]
 * has determinant a^2 and trace b - 1 - a^2, so a Hopf bifurcation sits at
 * b = 1 + a^2 with eigenvalues +-i a (period 2 pi / a at onset).
 *
 * The arrays are 0-based C arrays: u[0] is AUTO's U(1), par[1] is PAR(2).
 * Derivatives are column-major: dfdu[i + j*ndim] = dF_(i+1)/dU(j+1),
 * dfdp[i + j*ndim] = dF_(i+1)/dPAR(j+1).  They are used with JAC = 1 in the
 * constants file; with JAC = 0 the driver differentiates func numerically and
 * func may ignore ijac. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)icp;
    const double x = u[0], y = u[1], a = par[0], b = par[1];
    f[0] = a - (b + 1.0) * x + x * x * y;
    f[1] = b * x - x * x * y;
    if (ijac == 0) return 0;
    dfdu[0 + 0 * ndim] = -(b + 1.0) + 2.0 * x * y;  /* dF1/dx */
    dfdu[1 + 0 * ndim] = b - 2.0 * x * y;           /* dF2/dx */
    dfdu[0 + 1 * ndim] = x * x;                     /* dF1/dy */
    dfdu[1 + 1 * ndim] = -x * x;                    /* dF2/dy */
    if (ijac == 1) return 0;
    dfdp[0 + 0 * ndim] = 1.0;                       /* dF1/da */
    dfdp[1 + 0 * ndim] = 0.0;                       /* dF2/da */
    dfdp[0 + 1 * ndim] = -x;                        /* dF1/db */
    dfdp[1 + 1 * ndim] = x;                         /* dF2/db */
    return 0;
}

/* The starting point of IRS = 0: the equilibrium at a = 1, b = 1/2. */
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    const double a = 1.0, b = 0.5;
    par[0] = a;
    par[1] = b;
    u[0] = a;
    u[1] = b / a;
    return 0;
}

/* Not used by this problem (no boundary/integral conditions, no optimisation,
 * no extra output parameters), but every user file defines all six. */
int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
