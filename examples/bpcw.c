/* bpcw: a pitchfork of non-circular cycles.  A van der Pol-like oscillator in (x, y) with
 * a Z2-symmetric z equation,
 *   x' = y,  y' = -x + (p - x^2) y,  z' = z (q - x^2 - z^2),   p = PAR(1), q = PAR(2),
 * has a Hopf point at p = 0 and a family of cycles with z = 0 whose z-multiplier
 * exp(T (q - <x^2>)) passes +1 where q = <x^2> (the mean over the orbit): a BP of cycles,
 * continued in (p, q) with ISW = 2.  No closed form (the orbit is not a circle and the
 * adjoint null function w = (0, 0, w_z), w_z' = -T (q - x^2) w_z, is not constant): the
 * tests compare with the stock AUTO-07p. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], z = u[2], p = par[0], q = par[1];
    f[0] = y;
    f[1] = -x + (p - x * x) * y;
    f[2] = z * (q - x * x - z * z);
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    par[0] = -0.5;
    par[1] = 0.5;
    u[0] = u[1] = u[2] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
