/* ab: the A -> B reaction in a stirred tank (AUTO's classic demo problem)
 *   U1' = -U1 + P1 (1 - U1) exp(U2)
 *   U2' = -U2 + P1 P2 (1 - U1) exp(U2) - P3 U2
 * with P2 = 14, P3 = 2, starting from the trivial state at P1 = 0. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp;
    double u1 = u[0], u2 = u[1], p1 = par[0], p2 = par[1], p3 = par[2];
    double e = exp(u2);
    f[0] = -u1 + p1 * (1 - u1) * e;
    f[1] = -u2 + p1 * p2 * (1 - u1) * e - p3 * u2;
    if (ijac == 0) return 0;
    /* column-major: dfdu[i + j*ndim] = dF_i / dU_j */
    dfdu[0] = -1 - p1 * e;
    dfdu[1] = -p1 * p2 * e;
    dfdu[2] = p1 * (1 - u1) * e;
    dfdu[3] = -1 + p1 * p2 * (1 - u1) * e - p3;
    if (ijac == 1) return 0;
    dfdp[0] = (1 - u1) * e;
    dfdp[1] = p2 * (1 - u1) * e;
    dfdp[2] = 0;
    dfdp[3] = p1 * (1 - u1) * e;
    dfdp[4] = 0;
    dfdp[5] = -u2;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    par[0] = 0.0;
    par[1] = 14.0;
    par[2] = 2.0;
    u[0] = 0.0;
    u[1] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
