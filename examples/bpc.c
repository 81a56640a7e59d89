/* bpc: a pitchfork of periodic orbits.  A Hopf normal form in (x, y) with a
 * Z2-symmetric z equation,
 *   x' = x (p - r^2) - y (1 + z^2),  y' = x (1 + z^2) + y (p - r^2),
 *   z' = z (q - r^2 - z^2),          r^2 = x^2 + y^2, p = PAR(1), q = PAR(2),
 * has a Hopf point at p = 0 and the family z = 0, r^2 = p, T = 2 pi, whose
 * z-multiplier exp(2 pi (q - p)) passes +1 at p = q: a BP of cycles.  The
 * family that crosses there is z^2 = q - p, r^2 = p, T = 2 pi / (1 + q - p)
 * (p < q); at p = q / 2 it has |z| = sqrt(q / 2), T = 2 pi / (1 + q / 2). */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], z = u[2], p = par[0], q = par[1];
    double r2 = x * x + y * y, w = 1.0 + z * z;
    f[0] = x * (p - r2) - y * w;
    f[1] = x * w + y * (p - r2);
    f[2] = z * (q - r2 - z * z);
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
