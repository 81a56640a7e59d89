/* osc: a lambda-omega oscillator whose period depends on the amplitude
 *   U1' = P1 U1 - w U2 - U1 r2,   U2' = w U1 + P1 U2 - U2 r2,
 *   r2 = U1^2 + U2^2,  w = P2 + P3 r2.
 * For P1 > 0 the circle r2 = P1 is a stable periodic orbit of period
 * 2 pi / (P2 + P3 P1); the origin has a Hopf point at P1 = 0. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], p1 = par[0], p2 = par[1], p3 = par[2];
    double r2 = x * x + y * y, w = p2 + p3 * r2;
    f[0] = p1 * x - w * y - x * r2;
    f[1] = w * x + p1 * y - y * r2;
    return 0;
}

/* the orbit at P1 = 0.25 (r = 0.5), with the time t in [0, 1] of one period */
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim;
    const double pi = 4.0 * atan(1.0);
    par[0] = 0.25;
    par[1] = 1.0;
    par[2] = 2.0;
    par[10] = 2.0 * pi / (1.0 + 2.0 * 0.25);
    u[0] = 0.5 * cos(2.0 * pi * t);
    u[1] = 0.5 * sin(2.0 * pi * t);
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
