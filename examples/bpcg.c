/* bpcg: bpc with its symmetry broken by PAR(3) = s,
 *   x' = x (p - r^2) - y (1 + z^2),  y' = x (1 + z^2) + y (p - r^2),
 *   z' = z (q - r^2 - z^2) + s,      r^2 = x^2 + y^2, p = PAR(1), q = PAR(2), s = PAR(3).
 * At s = 0 it is bpc: the cycles z = 0, r^2 = p, T = 2 pi have a pitchfork (a BP of
 * cycles) at p = q.  s != 0 unfolds it (the adjoint null function (0, 0, const) is not
 * orthogonal to f_s = (0, 0, 1)), so in (p, q, s) the BPs of cycles are generic: a curve
 * in three parameters (ISW = 3), in closed form p = q, s = 0, r^2 = p, T = 2 pi. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], z = u[2], p = par[0], q = par[1];
    double r2 = x * x + y * y, w = 1.0 + z * z;
    f[0] = x * (p - r2) - y * w;
    f[1] = x * w + y * (p - r2);
    f[2] = z * (q - r2 - z * z) + par[2];
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    par[0] = -0.5;
    par[1] = 0.5;
    par[2] = 0.0;
    u[0] = u[1] = u[2] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
